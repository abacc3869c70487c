"""Print a cavity run's summary beside its published references: the square cavity against
de Vahl Davis (1983) and the paper's Table 1, the cube against Tric et al. (2000) with
Wakashima & Saitoh and Fusegi et al. beside it (mpsph.reference gives the sources).

    python -m mpsph.compare runs/cavity2d/summary.json

A summary with no reference table (another scene, an Ra that is not tabulated, a summary that
does not say its dimension) is refused with a one-line reason and exit 2.
"""
import argparse
import sys

from mpsph.io import summary as summary_io

from . import reference

QUANTITIES = (("nu_mean", "Nu-bar"), ("nu_hot", "Nu0 (hot wall)"), ("u_max", "u_max (alpha/L)"),
              ("u_max_y", "  at y"), ("v_max", "v_max (alpha/L)"), ("v_max_x", "  at x"))


class NoReference(ValueError):
    """The summary has nothing to be compared with; the message says why, in one line."""


def _row(label, v, r, others=""):
    return f"{label:22s} {v:10.4f} {r:12.4f} {100 * (v - r) / r:7.2f}%{others}"


def _head(s, key):
    return (f"{s['case']} ({s['dim']}D) at Ra = {key:.0e}, dx = 1/{round(1 / s['dx'])}, {s['steps']} steps, "
            f"t = {s['t_end']:.4g}, steady = {s['steady']}")


def _square(s, key):
    ref = reference.DE_VAHL_DAVIS[key]
    lines = [_head(s, key), f"{'quantity':22s} {'mpsph':>10s} {'de Vahl Davis':>12s} {'error':>8s}"]
    lines += [_row(label, s[k], ref[k]) for k, label in QUANTITIES if s.get(k) is not None]
    t1 = reference.PAPER_TABLE1[key]
    lines.append(f"paper (Table 1) Nu-bar: SPH 1/50 {t1['sph50']}, 1/100 {t1['sph100']}, "
                 f"1/200 {t1['sph200']}; FEM {t1['fem']}")
    return lines


def _cube(s, key):
    ref = reference.CUBE[key]
    lines = [_head(s, key), f"{'quantity':22s} {'mpsph':>10s} {'reference':>12s} {'error':>8s}"]
    for k, label, table in (("nu_hot", "Nu hot wall", "nu_hot"), ("nu_mean", "Nu-bar (volume)", "nu_hot"),
                            ("nu_hot_midplane", "Nu hot wall, z = 1/2", "nu_hot_midplane")):
        if s.get(k) is not None:
            (_, r), rest = ref[table][0], ref[table][1:]
            lines.append(_row(label, s[k], r, "   (" + "; ".join(f"{n} {v:.4f}" for n, v in rest) + ")"))
    lines.append("reference: " + ref["nu_hot"][0][0] + "; all " + reference.CUBE_SOURCE)
    return lines


def table(s):
    """The comparison as text; raises NoReference when there is none for this summary."""
    if s.get("nu_mean") is None:
        raise NoReference(f"{s.get('case', '?')} is not a heated-cavity run (no Nusselt numbers)")
    dim = s.get("dim")
    if dim not in (2, 3):
        raise NoReference(f"{s.get('case', '?')}: the summary does not say its dimension (written by mpsph "
                          f"before 0.2.0); rerun it")
    tab, name = (reference.DE_VAHL_DAVIS, "de Vahl Davis (2D)") if dim == 2 else (reference.CUBE, "the cube (3D)")
    ra = s.get("Ra")
    key = reference.nearest_ra(ra, tab) if ra else None
    if key is None:
        listed = ", ".join(f"{k:.0e}" for k in tab)
        raise NoReference(f"{s['case']}: Ra = {ra} has no reference in {name}; tabulated: {listed}")
    return "\n".join(_square(s, key) if dim == 2 else _cube(s, key))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m mpsph.compare", description=__doc__.splitlines()[0])
    ap.add_argument("summary", help="path to a summary.json of a cavity run")
    a = ap.parse_args(argv)
    try:
        s = summary_io.read(a.summary)
        print(table(s))
    except (OSError, ValueError) as exc:
        why = exc if isinstance(exc, NoReference) else f"cannot read {a.summary}: {exc}"
        print(f"mpsph.compare: error: {why}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
