"""Convergence studies over three resolutions: the observed order, the Richardson-extrapolated value
and the grid convergence index as its uncertainty, by the procedure of Celik, Ghia, Roache,
Freitas, Coleman & Raad (2008), "Procedure for estimation and reporting of uncertainty due to
discretization in CFD applications", J. Fluids Eng. 130, 078001 (Roache's GCI, safety factor
1.25 for three grids).

The uncertainty of the extrapolated value is taken as the fine grid's GCI band, GCI21 |phi_1|,
which is 1.25 |phi_ext - phi_1|: a row agrees with a reference when the reference lies within
phi_ext +- that.  Oscillatory convergence (the two differences of opposite sign) and divergence
(the finer difference the larger) give no extrapolation: they are reported as such."""
import math

SAFETY = 1.25
# below this observed order the three resolutions are taken as outside the asymptotic range: the GCI
# band, 1.25 |f1 - f2| / (r^p - 1), widens without bound as p falls (p = 0.18 at r = 2: 9.6 times the
# finest difference), so such a study agrees with nothing (Celik et al.: an apparent order far from
# the formal one means the extrapolation is not to be trusted)
MIN_ORDER = 0.5


def observed_order(h, phi, iterations=100):
    """The apparent order p of Celik et al.'s eq. (3): |ln|e32/e21| + q(p)| / ln r21 with
    q(p) = ln((r21^p - s)/(r32^p - s)), s = sign(e32/e21), by fixed-point iteration (q = 0 and the
    closed form when the refinement ratio is constant).  h: the three spacings, finest first."""
    h1, h2, h3 = h
    f1, f2, f3 = phi
    e21, e32 = f2 - f1, f3 - f2
    r21, r32 = h2 / h1, h3 / h2
    if e21 == 0.0 or e32 == 0.0:
        return math.nan
    s = math.copysign(1.0, e32 / e21)
    p = abs(math.log(abs(e32 / e21))) / math.log(r21)
    for _ in range(iterations):
        q = math.log((r21**p - s) / (r32**p - s)) if p > 0 else 0.0
        new = abs(math.log(abs(e32 / e21)) + q) / math.log(r21)
        if abs(new - p) < 1e-12 * max(1.0, p):
            return new
        p = new
    return p


def study(h, phi):
    """The convergence study of values phi at spacings h (three each, any order): {h, phi (finest
    first), ratio (e21/e32, the convergence ratio), kind (monotone, oscillatory, divergent or
    converged: the two finest equal), order, extrapolated, gci (relative, of the finest),
    uncertainty (absolute, of the extrapolated value)}; extrapolated, gci and uncertainty are None
    unless the convergence is monotone or converged, the order unless it is monotone."""
    if len(h) != 3 or len(phi) != 3:
        raise ValueError(f"a convergence study takes three resolutions, got {len(h)} spacings and "
                         f"{len(phi)} values")
    pairs = sorted(zip(h, phi))
    h, phi = [float(a) for a, _ in pairs], [float(b) for _, b in pairs]
    if len(set(h)) < 3:
        raise ValueError(f"a convergence study needs three distinct spacings, got {h}")
    f1, f2, f3 = phi
    e21, e32 = f2 - f1, f3 - f2
    out = {"h": h, "phi": phi, "ratio": None, "kind": None, "order": None, "extrapolated": None, "gci": None,
           "uncertainty": None}
    if e21 == 0.0:          # the two finest equal: nothing left to extrapolate
        out.update(kind="converged", ratio=0.0, extrapolated=f1, gci=0.0, uncertainty=0.0)
        return out
    if e32 == 0.0:
        out.update(kind="divergent")
        return out
    R = e21 / e32
    out["ratio"] = R
    if R < 0:
        out["kind"] = "oscillatory"
        return out
    if R >= 1:
        out["kind"] = "divergent"
        return out
    p = observed_order(h, phi)
    rp = (h[1] / h[0]) ** p
    ext = (rp * f1 - f2) / (rp - 1.0)
    gci = SAFETY * abs((f1 - f2) / f1) / (rp - 1.0) if f1 != 0.0 else math.inf
    out.update(kind="monotone", order=p, extrapolated=ext, gci=gci, uncertainty=SAFETY * abs(ext - f1))
    return out


def agrees(result, reference):
    """Whether the reference lies within the extrapolated value +- its uncertainty (False where the
    study did not converge monotonically, or did at an order below MIN_ORDER)."""
    if result["kind"] not in ("monotone", "converged") or not asymptotic(result):
        return False
    return abs(reference - result["extrapolated"]) <= result["uncertainty"]


def asymptotic(result):
    """Whether a monotone study's observed order reaches MIN_ORDER (True for every other kind)."""
    return result["kind"] != "monotone" or result["order"] >= MIN_ORDER


def cells(result, reference, digits=4):
    """A study's cells of a report's row: its kind, the order, 'extrapolated ± uncertainty' and
    whether it agrees with the reference ('yes'/'no', 'no (p < 0.5)' where the order is too low to
    trust the band); a dash where the study gives none."""
    ext, band = result["extrapolated"], result["uncertainty"]
    verdict = ("yes" if agrees(result, reference) else "no" if asymptotic(result)
               else f"no (p < {MIN_ORDER:g})")
    return [result["kind"], "—" if result["order"] is None else f"{result['order']:.2f}",
            "—" if ext is None else f"{ext:.{digits}g} ± {band:.2g}", verdict]
