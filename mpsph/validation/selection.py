"""Which method reaches an error level, from which resolution, and at what cost: the rules of
docs/validation/pareto.md.  A method's errors are signed (relative to the reference), each with
its error bar; its cost is machine-free, force evaluations x particles (steps x the integrator's
evaluations a step x particles): the wall time of a run made beside other work carries that
machine's load, so it decides nothing here."""
from mpsph.validation.convergence import study

# a run whose error exceeds this has failed, whether or not it completed
FAILED = 1.0
# two errors within this share of each other are the same error when a default is decided: the
# integrators' differences on a drop (+8.14% against +8.09%) decide nothing, a visibly worse method
# (+1.74% against +1.12%) does not pass
TIE = 0.05


def one_sign(values):
    return all(v > 0 for v in values) or all(v < 0 for v in values)


def reached_at(errors, level):
    """The coarsest resolution from which a method reaches `level`, or None.  errors: {resolution:
    (signed error, bar)} of the runs it completed.  A resolution counts when the error, its bar
    included, is within the level there and at every finer resolution run, and either

    - through at least two finer resolutions the error keeps one sign and shrinks, or
    - the method's three finest resolutions converge monotonically (mpsph.validation.convergence)
      to an error whose band, |extrapolated| + its uncertainty, lies within the level, and the
      errors from this resolution on have the extrapolated error's sign.

    An error that crosses zero (+, -, -) so reaches nothing at the resolution of its crossing, and
    the finest resolution run never passes for want of finer ones alone."""
    res = sorted(errors)
    s = converges(errors)
    within = s is not None and abs(s["extrapolated"]) + s["uncertainty"] <= level
    limit = s["extrapolated"] if within else None
    for i, r in enumerate(res):
        onwards = [errors[q] for q in res[i:]]
        if any(abs(e) + bar > level for e, bar in onwards):
            continue
        values = [e for e, _ in onwards]
        if len(values) >= 3 and one_sign(values) and all(abs(b) < abs(a) for a, b in zip(values, values[1:])):
            return r
        if limit is not None and all(v * limit >= 0 for v in values):
            return r
    return None


def cheapest(points, level, left_out=()):
    """The point (a dict with method, resolution, cost, error, bar) of least cost among those at
    which their method reaches `level` (reached_at), or None.  A method in `left_out` (one that
    stopped at a resolution), or with a run over FAILED, takes no part."""
    methods = {}
    for p in points:
        methods.setdefault(p["method"], []).append(p)
    best = None
    for method, runs in methods.items():
        if method in left_out or any(abs(p["error"]) > FAILED for p in runs):
            continue
        r = reached_at({p["resolution"]: (p["error"], p["bar"]) for p in runs}, level)
        if r is None:
            continue
        p = next(p for p in runs if p["resolution"] == r)
        if best is None or p["cost"] < best["cost"]:
            best = p
    return best


def converges(errors):
    """The convergence study of a method's three finest resolutions (errors: {resolution: (signed
    error, bar)}) where they converge monotonically, else None."""
    res = sorted(errors)[-3:]
    if len(res) < 3:
        return None
    s = study([1.0 / r for r in res], [errors[r][0] for r in res])
    return s if s["kind"] in ("monotone", "converged") else None


def band(errors):
    """The error a method is known to be within, from the finest resolutions it ran (errors:
    {resolution: (signed error, bar)}): where its three finest converge monotonically, the
    converged error and its uncertainty, |extrapolated| + uncertainty (mpsph.validation.convergence);
    otherwise, with no convergence shown, the larger |error| + bar of its two finest.  None with
    fewer than two resolutions."""
    if len(errors) < 2:
        return None
    s = converges(errors)
    if s is not None:
        return abs(s["extrapolated"]) + s["uncertainty"]
    return max(abs(errors[r][0]) + errors[r][1] for r in sorted(errors)[-2:])


def _upper(p):
    """A point's |error| at the upper end of its bar."""
    return abs(p["error"]) + p["bar"]


def replaces(candidate, default):
    """Whether a method may replace a case file's method, and why not (one line a reason).
    candidate, default: {scene: [points]} (points as cheapest takes them, with "stopped": True on a
    run that went unstable) over every scene that runs the case file.  It may where, in every
    scene, it completed each resolution the default ran without failing, at each of them its
    |error| + bar is no larger than the default's (to within TIE of it: a fluctuating or a larger
    error counts against it) and its cost no higher, and it is better at each of them in one of
    the two: cheaper, or more accurate by more than TIE (so that a method as dear and more
    accurate may replace the default, as one as accurate and cheaper may).  Every resolution
    counts, not the extrapolated band alone: over three resolutions of low observed order the
    band swings with differences far inside the bars, and a default that crosses zero at one
    resolution is held to its error there."""
    why = []
    for scene, mine in default.items():
        theirs = {p["resolution"]: p for p in candidate.get(scene, [])}
        own = {p["resolution"]: p for p in mine if not p.get("stopped")}
        gone = sorted(r for r in own if r not in theirs or theirs[r].get("stopped"))
        if gone:
            why.append(f"{scene}: not completed at resolution {', '.join(map(str, gone))}")
            continue
        if any(abs(theirs[r]["error"]) > FAILED for r in own):
            why.append(f"{scene}: a run off by more than {100 * FAILED:g}%")
            continue
        worse = [r for r in sorted(own) if _upper(theirs[r]) > (1.0 + TIE) * _upper(own[r])]
        if worse:
            pairs = (f"{r} ({100 * theirs[r]['error']:+.2f}% against {100 * own[r]['error']:+.2f}%)"
                     for r in worse)
            why.append(f"{scene}: less accurate at resolution " + ", ".join(pairs))
        dearer = sorted(r for r in own if theirs[r]["cost"] > own[r]["cost"])
        if dearer:
            why.append(f"{scene}: dearer at resolution {', '.join(map(str, dearer))}")
        cheaper = all(theirs[r]["cost"] < own[r]["cost"] for r in own)
        better = all(_upper(theirs[r]) < (1.0 - TIE) * _upper(own[r]) for r in own)
        if not (worse or dearer or cheaper or better):
            why.append(f"{scene}: neither cheaper nor more accurate at every resolution")
    return not why, why
