"""Print a cavity run's summary beside de Vahl Davis (1983) and the paper's Table 1.

    python -m mpsph.compare runs/cavity2d/summary.json
"""
import argparse
import sys

from mpsph.io import summary as summary_io

from . import reference

QUANTITIES = (("nu_mean", "Nu-bar"), ("nu_hot", "Nu0 (hot wall)"), ("u_max", "u_max (alpha/L)"),
              ("u_max_y", "  at y"), ("v_max", "v_max (alpha/L)"), ("v_max_x", "  at x"))


def table(s):
    ra = s.get("Ra")
    key = reference.nearest_ra(ra) if ra else None
    if key is None:
        return f"{s['case']}: Ra = {ra} has no de Vahl Davis reference (tabulated: 1e3, 1e4, 1e5, 1e6)"
    ref = reference.DE_VAHL_DAVIS[key]
    lines = [f"{s['case']} at Ra = {key:.0e}, dx = 1/{round(1 / s['dx'])}, {s['steps']} steps, "
             f"t = {s['t_end']:.4g}, steady = {s['steady']}",
             f"{'quantity':18s} {'mpsph':>10s} {'de Vahl Davis':>14s} {'error':>8s}"]
    for k, label in QUANTITIES:
        v, r = s.get(k), ref[k]
        if v is None:
            continue
        lines.append(f"{label:18s} {v:10.4f} {r:14.4f} {100 * (v - r) / r:7.2f}%")
    t1 = reference.PAPER_TABLE1[key]
    lines.append(f"paper (Table 1) Nu-bar: SPH 1/50 {t1['sph50']}, 1/100 {t1['sph100']}, "
                 f"1/200 {t1['sph200']}; FEM {t1['fem']}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m mpsph.compare", description=__doc__.splitlines()[0])
    ap.add_argument("summary", help="path to a summary.json of a cavity run")
    a = ap.parse_args(argv)
    try:
        s = summary_io.read(a.summary)
    except (OSError, ValueError) as exc:
        print(f"mpsph.compare: error: cannot read {a.summary}: {exc}", file=sys.stderr)
        return 2
    if s.get("nu_mean") is None:
        print(f"mpsph.compare: error: {a.summary} is not a heated-cavity run", file=sys.stderr)
        return 2
    print(table(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
