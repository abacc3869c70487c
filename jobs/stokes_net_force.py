"""The net surface force on a migrating drop through a Stokes-limit run, for each form of the
surface force: what makes CSF's drop speed up as it moves.

    .venv/bin/python jobs/stokes_net_force.py      # about 10 minutes on one core

The run is jobs/validate_droplet.py's s2_L4_r1_long (cases/droplet2d.toml at Re = Ma = 0.01,
ratios 1, a 4R box, R/dx 10, to t = 0.16), once with CSF and once with the surface stress's form.
Every 1/40 of the run: the drop's height, U*, and the total surface force on the drop's own
particles (mpsph.app.surface_check.surface_forces over them) along y, in units of the exact Marangoni
force on the interface, pi R sigma_T G (positive: toward the cold wall, the force's own
direction; the drop migrates the other way).  Writes docs/validation/data/droplet/net_force.json,
which docs/validation/droplet.md's report reads.
"""
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "jobs"))
from validate_droplet import CAMPAIGN, KEPT  # noqa: E402

from mpsph.app.surface_check import gradient, surface_forces  # noqa: E402
from mpsph.measures.drops import measure  # noqa: E402
from mpsph.setup.case import load  # noqa: E402
from mpsph.solver.simulation import Simulation  # noqa: E402

END, SAMPLES = 0.16, 40
OUT = KEPT / "net_force.json"


def history(form):
    _, case_name, sets = CAMPAIGN["s2_L4_r1_long"]
    case = load(ROOT / "cases" / f"{case_name}.toml", sets + [f"numerics.surface_force={form}"])
    sim = Simulation(case)
    exact = math.pi * case.radius * case.sigma_T * gradient(case)
    rows, due = [], 0.0

    def sample():
        sim.refresh()
        m = measure(sim)
        f = surface_forces(sim, sim.p.phase[sim.fluid] == 1)["force"]
        rows.append([sim.t, m["centroid"][1], m["u_star"], float(f[1] / exact)])
        print(f"{form:6s} t {sim.t:.4f}  y {m['centroid'][1]:.5f}  U* {m['u_star']:.4f}  net "
              f"{rows[-1][3]:+.4f}",
              flush=True)
    while sim.t < END:
        if sim.t >= due:
            sample()
            due += END / SAMPLES
        sim.step()
    sample()
    return {"dx": case.dx, "radius": case.radius, "columns": ["t", "y", "u_star", "net_force"], "rows": rows}


def main():
    OUT.write_text(json.dumps({form: history(form) for form in ("csf", "stress")}, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
