"""Verification against analytic solutions, each as a convergence study over three resolutions.

    .venv/bin/python jobs/verify.py                  # the missing runs, then the report
    .venv/bin/python jobs/verify.py --rerun          # every run again
    .venv/bin/python jobs/verify.py --report-only    # docs/validation/verification.md from the kept runs

Each scene runs its case file at three resolutions in the ratio 2 (one of them the case file's
own, which the tests run and hold to the limit quoted); each run's measure is kept, with the
version and git revision that made it, in docs/validation/data/verification/, and the report
(observed order, Richardson-extrapolated value and its uncertainty, mpsph.validation.convergence)
is built from those files alone.
"""
import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from campaigns import provenance  # noqa: E402

from mpsph.run.runner import run  # noqa: E402
from mpsph.setup.case import load  # noqa: E402
from mpsph.solver.simulation import Simulation  # noqa: E402
from mpsph.validation import convergence  # noqa: E402
from mpsph.validation.analytic import duct, poiseuille, slab_conduction  # noqa: E402

DOC = ROOT / "docs" / "validation" / "verification.md"
KEPT = ROOT / "docs" / "validation" / "data" / "verification"


def conduction(c, sim, summary):
    f = sim.fluid
    return float(np.abs(sim.p.T[f] - slab_conduction(sim.p.x[f, 0], sim.t)).max())


def channel(c, sim, summary):
    f = sim.fluid
    return float(np.abs(sim.p.v[f, 0] - poiseuille(sim.p.x[f, 1], c.size[1])).max())


def square_duct(c, sim, summary):
    """The largest error against the duct's series, in units of its centre speed."""
    f = sim.fluid
    H, W = c.size[1], c.size[2]
    exact = duct(sim.p.x[f, 1], sim.p.x[f, 2], H, W, 8.0 / H**2)
    return float(np.abs(sim.p.v[f, 0] - exact).max() / duct(H / 2, W / 2, H, W, 8.0 / H**2))


def hydrostatic(c, sim, summary):
    sim.refresh()
    f = sim.fluid
    y, p = sim.p.x[f, 1], sim.p.p[f]
    g, H = -c.gravity[1], c.size[1]
    return float(np.abs((p - p.mean()) - g * c.rho0 * (y.mean() - y)).max() / (c.rho0 * g * H))


def taylor_green(c, sim, summary):
    """The scene's own measure (mpsph.scenes.taylor_green): the slope of the mode's log amplitude
    against the analytic rate, less one."""
    return float(summary["decay_rate_error"])


def compressible_floor(case_name, sets, finest):
    """What the hydrostatic measure tends to as dx -> 0: the fluid is weakly compressible, so its
    density grows with depth by g h / c^2 and its pressure departs from the incompressible
    rho g h by (g / 2c^2)((ybar - y)^2 - mean), whose largest size over the particles' rows
    (dx/2 to H - dx/2) at the finest spacing, in units of rho g H, is returned with c."""
    c = load(str(ROOT / "cases" / f"{case_name}.toml"), [*sets, f"geometry.resolution={finest}"])
    g, H = -c.gravity[1], c.size[1]
    y = np.linspace(0.5 * c.dx, H - 0.5 * c.dx, round(H / c.dx))
    q = (y.mean() - y) ** 2
    return float(np.abs(q - q.mean()).max() * g / (2 * c.c**2) / H), c.c


# name: case file, its overrides, the three resolutions, what is measured, its analytic value,
# the limit the tests hold the case file's own resolution to, the measure
SCENES = {
    "conduction": ("conduction2d", (), (50, 100, 200), "transient slab conduction, t = 0.05",
                   "max abs(T - Fourier series) / dT", 0.0, 0.01, conduction),
    # periodic in x, where the flow does not vary: 0.6 wide, two kernel supports at 1/15
    "channel": ("channel2d", ("geometry.size=[0.6,1.0]",), (15, 30, 60), "body-force channel flow, steady",
                "max abs(u - Poiseuille) / u_max", 0.0, 0.02, channel),
    # the channel in 3D between walls in y and z, by the cube's method (Wendland, the summation density):
    # its slowest mode decays as exp(-2 pi^2 nu t), so t = 0.5 leaves 5e-5 of the start-up
    "duct": ("channel2d", ("case.dim=3", "geometry.size=[0.7,1.0,1.0]", 'boundary.z_lo={type="wall"}',
                           'boundary.z_hi={type="wall"}', "numerics.kernel=wendland",
                           "numerics.density=summation", "run.end_time=0.5"), (10, 20, 40),
             "body-force square-duct flow, steady, 3D, Wendland and the summation density",
             "max abs(u - duct series) / u_max", 0.0, 0.04, square_duct),
    "hydrostatic": ("hydrostatic2d", (), (20, 40, 80), "closed hydrostatic box, t = 5",
                    "max abs(p - rho g h) / (rho g H)", 0.0, 0.01, hydrostatic),
    "taylor_green": ("tgv2d", ("run.check_every=20",), (25, 50, 100),
                     "Taylor-Green vortex, Re = 100, one turnover", "decay rate / analytic rate - 1", 0.0,
                     0.02, taylor_green),
}


def kept(name, res):
    return KEPT / f"{name}_r{res}.json"


def run_one(name, res):
    case_name, sets, _, _, _, _, _, measure = SCENES[name]
    c = load(str(ROOT / "cases" / f"{case_name}.toml"), [*sets, f"geometry.resolution={res}"])
    sim = Simulation(c)
    t0 = time.perf_counter()
    s = run(c, None, progress=False, sim=sim)
    wall = time.perf_counter() - t0
    out = {"scene": name, "case": case_name, "resolution": res, "value": measure(c, sim, s), "wall_s": wall,
           "steps": s["steps"], "t_end": s["t_end"], "particles": s["particles"], "machine": platform.node(),
           **{k: s.get(k) for k in ("mpsph_version", "git_revision", "git_dirty")}}
    KEPT.mkdir(parents=True, exist_ok=True)
    kept(name, res).write_text(json.dumps(out, indent=1) + "\n")
    print(f"{name} at resolution {res}: {out['value']:+.4e} ({wall:.0f} s)", flush=True)
    return out


def report():
    lines = ["# Verification against analytic solutions", "",
             "Each scene at three resolutions in the ratio 2, one of them its case file's own (which the",
             "tests run and hold to the limit, in brackets). For each: the measure at each resolution, the",
             "observed order p, the Richardson-extrapolated value and its uncertainty U (the fine grid's",
             "GCI band, Celik et al. 2008, J. Fluids Eng. 130, 078001: `mpsph.validation.convergence`).",
             "The analytic value of every measure is 0; a row agrees when 0 lies within the",
             "extrapolated value ± U. Oscillatory or divergent convergence gives no extrapolation and",
             "never agrees.", "",
             "Regenerate: `.venv/bin/python jobs/verify.py` (the runs missing from",
             "`docs/validation/data/verification/`), `--report-only` for this page from them.", "",
             "| scene | measure | coarse | middle | fine | convergence | p | extrapolated ± U "
             "| agrees | wall s | made by |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    notes = []
    for name, (case_name, _, resolutions, label, what, ref, limit, _) in SCENES.items():
        own = load(str(ROOT / "cases" / f"{case_name}.toml")).model.geometry.resolution
        got = [json.loads(kept(name, r).read_text()) if kept(name, r).exists() else None for r in resolutions]
        cells = [(f"{s['value']:+.3e}" if s else "—") + f" at 1/{r}"
                 + (f" (limit {limit:g})" if r == own else "") for s, r in zip(got, resolutions)]
        if all(got):
            st = convergence.study([1 / r for r in resolutions], [s["value"] for s in got])
            tail = convergence.cells(st, ref, digits=3)
            if name == "hydrostatic" and st["extrapolated"] is not None:
                floor, c = compressible_floor(case_name, SCENES[name][1], resolutions[-1])
                notes.append(f"The hydrostatic box converges to {st['extrapolated']:.3g}, not 0: its fluid "
                             f"is weakly compressible (c = {c:g}), so its pressure departs from the "
                             "incompressible rho g h by the density's growth with depth, "
                             f"{floor:.3g} of rho g H on the finest lattice's rows.")
        else:
            tail = ["not all three run", "", "", ""]
        if own not in resolutions:
            sets = ", ".join(SCENES[name][1])
            notes.append(f"The {label.split(',')[0]} is {case_name} with overrides ({sets}), "
                         f"whose resolution, {own}, is none of these; the tests hold 1/{resolutions[0]} to "
                         f"{limit:g}.")
        wall = sum(s["wall_s"] for s in got if s)
        made = ", ".join(sorted({provenance(s) for s in got if s}))
        lines.append(f"| {label} | {what} | " + " | ".join(cells + tail) + f" | {wall:.0f} | {made} |")
    lines += [""] + [n + "\n" for n in notes]
    lines += [f"Machine: {platform.node()}, {os.cpu_count()} cores; each run's wall time and revision "
              "are in its kept file.", ""]
    DOC.write_text("\n".join(lines))
    print(f"wrote {DOC}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rerun", action="store_true", help="run every resolution again")
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--scene", nargs="+", choices=list(SCENES), default=list(SCENES))
    a = ap.parse_args()
    if not a.report_only:
        for name in a.scene:
            for res in SCENES[name][2]:
                if a.rerun or not kept(name, res).exists():
                    run_one(name, res)
    report()


if __name__ == "__main__":
    main()
