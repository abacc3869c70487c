"""Each scene's parts of the step and their share of it (summary.json's "parts", mpsph.solver.timers):
every case file in cases/, at a resolution that keeps it to seconds a step on one core, run for
STEPS steps after a warm-up in the same process (the kernels compiled or loaded from numba's
cache), one numba thread, no output.

    .venv/bin/python benchmarks/parts.py [CASE ...]   # writes docs/performance/parts.md
    .venv/bin/python benchmarks/parts.py --report-only

It also writes mpsph/app/step_costs.json, what `mpsph check` scales its time estimate from: per case,
each part's microseconds per particle-step (per wall particle for the walls stage, per fluid
particle for the rest) with the neighbours and curvature passes it was measured at.
"""
import json
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "performance" / "parts.md"
COSTS = ROOT / "mpsph" / "app" / "step_costs.json"
STEPS = 20
# the machine's 1-minute load average as the benchmark starts: what else shared its cores
LOAD_BEFORE = os.getloadavg()[0]
# the 3D cases and the production layer coarser than their files
RESOLUTION = {"cavity3d": 12, "benard3d": 10, "droplet3d": 12, "laplace3d": 12, "benard3d_layer": 8}
# the columns: the parts of mpsph.solver.timers, the interface's four stages together
COLUMNS = [
    ("neighbours", ("neighbours",)),
    ("halo", ("halo",)),
    ("number density", ("number density",)),
    ("walls", ("walls",)),
    ("interface", ("colour gradient", "curvature", "curvature pass", "curvature average")),
    ("rates", ("rates", "continuity")),
    ("updates", ("updates",)),
    ("reductions", ("reductions",)),
]


def measure(name, resolution=None):
    """(the case, its summary) of STEPS steps of cases/<name>.toml after a warm-up, one thread;
    at `resolution`, else the file's (RESOLUTION's for the coarsened ones)."""
    import numba

    from mpsph.run.runner import run
    from mpsph.setup.case import load
    numba.set_num_threads(1)
    sets = ["output.interval=0"]
    resolution = resolution or RESOLUTION.get(name)
    if resolution:
        sets.append(f"geometry.resolution={resolution}")
    path = ROOT / "cases" / f"{name}.toml"
    run(load(path, sets + ["run.max_steps=2"]), progress=False)            # warm-up
    case = load(path, sets + [f"run.max_steps={STEPS}"])
    return case, run(case, progress=False)


def costs_row(case, s, shares):
    """What mpsph.app.check scales: each part's microseconds per particle of its basis and step."""
    from mpsph.app import check
    from mpsph.initial import lattice
    counts = lattice.kind_counts(case)
    per_step_us = 1e6 * s["wall_time_s"] / s["steps"]
    basis = {
        col: counts["wall"] if col == "walls" else counts["fluid"] for col in shares
    }
    return {"flow": case.model.physics.flow, "dim": case.dim, "resolution": case.model.geometry.resolution,
            "kernel": case.model.numerics.kernel, "density": case.model.numerics.density,
            "fluid": counts["fluid"], "walls": counts["wall"],
            "neighbours": check.neighbours_per_particle(case, counts),
            "curvature_passes": case.model.numerics.curvature_passes, "us_per_step": per_step_us,
            "us_per_particle_step": {col: share * per_step_us / basis[col] for col, share in shares.items()
                                     if share > 0 and basis[col] > 0}}


def main():
    args = sys.argv[1:]
    report_only = args == ["--report-only"]
    names = [] if report_only else args or sorted(p.stem for p in (ROOT / "cases").glob("*.toml"))
    # the named cases measured again, the others' rows kept as they were measured
    costs = json.loads(COSTS.read_text())["cases"] if args else {}
    for name in names:
        case, s = measure(name)
        shares = {col: sum(s["parts"].get(k, {}).get("share") or 0.0 for k in keys) for col, keys in COLUMNS}
        shares["other"] = max(0.0, 1.0 - sum(shares.values()))
        costs[name] = {**costs_row(case, s, shares), "load_before": round(LOAD_BEFORE, 2)}
        print(name, f"{costs[name]['us_per_step'] / 1e3:.1f} ms/step",
              {k: round(v, 3) for k, v in shares.items()}, flush=True)
    import numba
    import numpy
    lines = ["# The parts of a step, by scene", "",
             "Regenerate: `.venv/bin/python benchmarks/parts.py` (a case name or several: those rows are "
             "measured again, the others kept; `--report-only`: the page from mpsph/app/step_costs.json).",
             "",
             f"Machine: {platform.node()}, {platform.machine()}, {os.cpu_count()} cores; Python "
             f"{platform.python_version()}, numpy {numpy.__version__}, numba {numba.__version__}; one numba "
             "thread, one rank. The load column is the machine's 1-minute load average as the row's run "
             "started (what else shared its cores).", "",
             "Each case file at its own resolution (the 3D ones coarser: "
             + ", ".join(f"{k} {v}" for k, v in RESOLUTION.items())
             + f"), {STEPS} steps after a warm-up of 2 in the same process, no output. A share is the part's "
             "wall time over the run's (summary.json's \"parts\", mpsph/solver/timers.py); \"—\": the part "
             "never ran (a scene without walls runs no walls stage, one phase no interface stages). The "
             "interface column is the colour gradient, the curvature and its averaging passes; neighbours "
             "is \"—\" where no rebuild fell in the timed steps (the scene starts at rest and its particles "
             "move less than half the skin; tgv2d moves at full speed from the start); rates includes the "
             "kick-drift-kick integrator's continuity pass; reductions are the dt limits, the skin test and "
             "the stability check; what is left (other) is the loop's Python between the parts and the "
             "monitor's measures.", "",
             "| case | particles | fluid | load | ms per step | " + " | ".join(c for c, _ in COLUMNS)
             + " | other |",
             "|---|---|---|---|---|" + "---|" * (len(COLUMNS) + 1)]
    for name, r in sorted(costs.items()):
        shares = row_shares(r)
        cells = [f"{100 * shares[c]:.1f}%" if c in shares else "—" for c, _ in COLUMNS]
        lines.append(f"| {name} | {r['fluid'] + r['walls']:,} | {r['fluid']:,} | {r['load_before']:.2f} | "
                     f"{r['us_per_step'] / 1e3:.1f} | " + " | ".join(cells)
                     + f" | {100 * shares['other']:.1f}% |")
    lines += ["", "`mpsph check` scales its time estimate from these runs (mpsph/app/step_costs.json, "
              "written with this page, which it is made from): the case of the same name, else the first "
              "of the same flow and dimension, by the fluid particles of the busiest rank (the walls stage "
              "by its wall particles), the neighbours of a particle (the pair stages) and the curvature "
              "passes (the interface)."]
    REPORT.write_text("\n".join(lines) + "\n")
    COSTS.write_text(json.dumps({"machine": f"{platform.node()} ({platform.machine()})",
                                 "made_by": "benchmarks/parts.py", "cases": costs}, indent=1) + "\n")
    print(f"wrote {REPORT} and {COSTS}")


def row_shares(r):
    """A kept row's parts as shares of its step (the parts that ran; "other" always)."""
    basis = {"walls": r["walls"]}
    shares = {col: us * basis.get(col, r["fluid"]) / r["us_per_step"]
              for col, us in r["us_per_particle_step"].items()}
    shares.setdefault("other", 0.0)
    return shares


if __name__ == "__main__":
    main()
