"""Time per step of the working tree against a baseline revision, interleaved on one machine.

    .venv/bin/python benchmarks/against_revision.py --against 848d91f

writes docs/performance/against-revision.md.

For each scene, `--pairs` pairs of fresh one-thread processes, the working tree's and the
baseline's in turn (the baseline's code laid out by jobs/bitwise.py, first on PYTHONPATH, with
a numba cache of its own), each taking three steps (compiling or loading the kernels), then
timing `steps` kick-drift-kick steps with a neighbour-list rebuild forced every 4.5 steps, as
benchmarks/cpu.py's production-like column does.  The report gives the median over pairs of
the ratio tree / baseline: pairing keeps it meaningful while the machine's speed drifts.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "jobs"))
from bitwise import baseline_tree  # noqa: E402

DOC = ROOT / "docs" / "performance" / "against-revision.md"
SCENES = [  # label, case, overrides, timed steps
    ("cavity2d 1/100", "cavity2d", ["geometry.resolution=100"], 150),
    ("cavity3d 1/30", "cavity3d", ["geometry.resolution=30"], 18),
    ("droplet2d R/dx 15", "droplet2d", [], 100),
]
KDK = ["numerics.integrator=kdk", "numerics.density=summation"]

ONE = r"""
import json, sys, time
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation
case, steps = sys.argv[1], int(sys.argv[2])
sim = Simulation(load(case, sys.argv[3:]))
for _ in range(3):
    sim.step()
t0 = time.perf_counter()
for k in range(steps):
    if k % 9 in (3, 8):     # two rebuilds in nine steps
        sim.rebuild()
    sim.step()
print(json.dumps(dict(per_step_s=(time.perf_counter() - t0) / steps)))
"""


def timed(script, case, sets, steps, pythonpath, cache):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "NUMBA_CACHE_DIR": str(cache)}
    if pythonpath:
        env["PYTHONPATH"] = str(pythonpath)
    r = subprocess.run([sys.executable, str(script), str(ROOT / "cases" / f"{case}.toml"), str(steps), *sets],
                       env=env, cwd=script.parent, capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])["per_step_s"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="the baseline git revision")
    ap.add_argument("--pairs", type=int, default=5)
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        old = baseline_tree(a.against, tmp)
        script = tmp / "steps.py"
        script.write_text(ONE)
        for label, case, sets, steps in SCENES:
            sets = sets + KDK
            for tree, cache in ((None, tmp / "cache-new"), (old, tmp / "cache-old")):   # compile once each
                timed(script, case, sets, 2, tree, cache)
            new_s, old_s = [], []
            for _ in range(a.pairs):
                new_s.append(timed(script, case, sets, steps, None, tmp / "cache-new"))
                old_s.append(timed(script, case, sets, steps, old, tmp / "cache-old"))
            ratio = statistics.median(n / o for n, o in zip(new_s, old_s))
            rows.append((label, statistics.median(old_s), statistics.median(new_s), ratio))
            print(f"{label}: {1e3 * rows[-1][1]:.1f} ms -> {1e3 * rows[-1][2]:.1f} ms per step, ratio "
                  f"{ratio:.3f}",
                  flush=True)
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                         text=True).stdout.strip()
    lines = ["# Time per step against a baseline revision", "",
             f"Regenerate: `.venv/bin/python benchmarks/against_revision.py --against {a.against}` "
             f"(working tree at {rev})", "",
             f"Machine: {platform.node()}, {platform.machine()}, {os.cpu_count()} cores; one thread; "
             f"{a.pairs} interleaved pairs of fresh processes per scene; kick-drift-kick with the summation "
             "density, a neighbour-list rebuild forced every 4.5 steps.", "",
             f"| scene | {a.against}, ms per step (median) | working tree, ms per step (median) | "
             "tree / baseline (median of pairs) |", "|---|---|---|---|"]
    lines += [f"| {label} | {1e3 * o:.1f} | {1e3 * n:.1f} | {r:.3f} |" for label, o, n, r in rows]
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
