"""Throughput as production runs see it: particles moving at the flow's full speed,
so that neighbour lists are rebuilt as they go, over the neighbour-list skin; and a 3D box
large enough to fill the cache hierarchy (over 200 000 particles).

    .venv/bin/python benchmarks/production.py     # -> docs/performance/production.md

Each figure is one fresh process on one thread: a first step (compiling or loading the kernels),
then mpsph.run.runner.run to the end, timed by its summary, with the neighbour-list rebuilds the
solver counts over those steps.  The Taylor-Green vortex starts at its full velocity (U = 1,
a rebuild every few steps at the default skin), the cavity at rest.
"""
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance" / "production.md"
DATA = ROOT / "docs" / "performance" / "data" / "production.json"
# both named: tgv2d.toml sets its own
INTEGRATORS = {"midpoint": ["numerics.integrator=midpoint", "numerics.density=continuity"],
               "kdk": ["numerics.integrator=kdk", "numerics.density=summation"]}
SKINS = (0.1, 0.25, 0.5, 0.75, 1.0)
# name, case, settings
SKIN_SCENE = ("tgv2d 1/100, t = 0.3", "tgv2d", ["geometry.resolution=100", "run.end_time=0.3"])
BIG = ("cavity3d 1/60 (216 000 "
       "fluid)", "cavity3d", ["geometry.resolution=60", "run.max_steps=6", "run.end_time=1e6"])

ONE = r"""
import json, sys, time
import numba
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation
from mpsph.run.runner import run
case = load(sys.argv[1], sys.argv[2:])
sim = Simulation(case)
sim.step()                      # compile or load the kernels, outside the timing
before = sim.rebuilds
s = run(case, None, progress=False, sim=sim)
print(json.dumps(dict(steps=s["steps"] - 1, wall=s["wall_time_s"], fluid=s["fluid_particles"],
                      rebuilds=sim.rebuilds - before, threads=numba.get_num_threads())))
"""


def one(case, sets):
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as fh:
        fh.write(ONE)
    try:
        r = subprocess.run(
            [sys.executable, fh.name, str(ROOT / "cases" / f"{case}.toml"), "output.interval=0", *sets],
            env={**os.environ, "NUMBA_NUM_THREADS": "1"},
            capture_output=True,
            text=True,
            check=True,
        )
    finally:
        os.remove(fh.name)
    rec = json.loads(r.stdout.strip().splitlines()[-1])
    rec["rate"] = rec["fluid"] * rec["steps"] / rec["wall"]
    return rec


def main():
    records = []
    label, case, sets = SKIN_SCENE
    for integrator, extra in INTEGRATORS.items():
        for skin in SKINS:
            rec = one(case, sets + extra + [f"numerics.skin={skin}"])
            rec.update(scene=label, integrator=integrator, skin=skin)
            records.append(rec)
            print(f"{label} {integrator:8s} skin {skin:4} dx: {rec['rate'] / 1e6:.3f} M/s, "
                  f"{rec['rebuilds'] / rec['steps']:.2f} rebuilds per step", flush=True)
    label, case, sets = BIG
    for integrator, extra in INTEGRATORS.items():
        rec = one(case, sets + extra)
        rec.update(scene=label, integrator=integrator, skin=0.25)
        records.append(rec)
        print(f"{label} {integrator:8s}: {rec['rate'] / 1e6:.3f} M/s", flush=True)
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps(records, indent=1) + "\n")
    write(records)


def write(records):
    lines = ["# Throughput as production runs see it", "",
             "Regenerate: `.venv/bin/python benchmarks/production.py`", "",
             f"Machine: {platform.node()}, {platform.machine()}, {os.cpu_count()} cores; one thread, one "
             "fresh process per figure (a single sample each: read the ratios within a table, not the last "
             "digit).", "",
             "## The neighbour-list skin, with particles at full speed", "",
             f"{SKIN_SCENE[0]}: the vortex moves at U = 1 from the start, so lists are rebuilt as a "
             "production run rebuilds them. The skin is in units of dx (`numerics.skin`, default 0.25).", "",
             "| integrator | skin / dx | steps | rebuilds per step | M fluid-particle steps/s "
             "|", "|---|---|---|---|---|"]
    best = {}
    for r in records:
        if r["scene"] != SKIN_SCENE[0]:
            continue
        lines.append(f"| {r['integrator']} | {r['skin']} | {r['steps']} | {r['rebuilds'] / r['steps']:.3f} | "
                     f"{r['rate'] / 1e6:.3f} |")
        if r["rate"] > best.get(r["integrator"], (0, None))[0]:
            best[r["integrator"]] = (r["rate"], r["skin"])
    lines += [""] + [f"- fastest skin for {k}: {v[1]} dx ({v[0] / 1e6:.3f} M/s)." for k, v in best.items()]
    lines += ["", f"## A 3D box that fills the caches: {BIG[0]}", "",
              "| integrator | fluid particles | steps | M fluid-particle steps/s |", "|---|---|---|---|"]
    for r in records:
        if r["scene"] == BIG[0]:
            lines.append(f"| {r['integrator']} | {r['fluid']} | {r['steps']} | {r['rate'] / 1e6:.3f} |")
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
