"""CPU throughput: fluid-particle steps per second per core, and numba compile time.

    .venv/bin/python benchmarks/cpu.py            # full table -> docs/performance/cpu.md
    .venv/bin/python benchmarks/cpu.py --quick    # fewer steps and repeats

Each figure is the median of `--repeats` fresh processes; a process builds the scene, takes
`warmup` steps (compiling or loading the kernels), then times `steps` steps with
time.perf_counter.  Compile time: the first two steps of a process against an empty
NUMBA_CACHE_DIR (cold) and against the populated one (cached), minus two timed steps.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance" / "cpu.md"

SCENES = [  # name, case, overrides, timed steps
    ("cavity2d 1/100", "cavity2d", ["geometry.resolution=100"], 100),
    ("tgv2d 1/100", "tgv2d", ["geometry.resolution=100"], 100),
    ("cavity3d 1/30", "cavity3d", ["geometry.resolution=30"], 10),
]


def one(case, sets, steps, warmup):
    """Run inside a fresh process: JSON line with setup, first-steps and timed-steps figures."""
    t0 = time.perf_counter()
    from mpsph.case import load
    from mpsph.solver import Simulation
    c = load(str(ROOT / "cases" / f"{case}.toml"), sets)
    sim = Simulation(c)
    t1 = time.perf_counter()
    for _ in range(warmup):
        sim.step()
    t2 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    t3 = time.perf_counter()
    import numba
    per_step = (t3 - t2) / steps
    print(json.dumps(dict(setup_s=t1 - t0, first_s=t2 - t1, per_step_s=per_step, fluid=int(sim.fluid.size),
                          particles=int(sim.p.n_own), pairs=int(sim.nl.pairs), threads=numba.get_num_threads(),
                          fluid_steps_per_s=sim.fluid.size / per_step, rebuilds=sim.rebuilds,
                          steps=sim.step_count)))


def spawn(case, sets, steps, warmup, threads, cache_dir=None):
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, __file__, "--one", case, str(steps), str(warmup), *sets],
                         env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", nargs="+", help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    if a.one:
        case, steps, warmup, *sets = a.one
        return one(case, sets, int(steps), int(warmup))
    reps = 1 if a.quick else a.repeats
    rows = []
    for label, case, sets, steps in SCENES:
        steps = max(2, steps // 5) if a.quick else steps
        for kernel in ("quintic", "wendland"):
            for threads in (1, 2):
                runs = [spawn(case, sets + [f"numerics.kernel={kernel}"], steps, 3, threads) for _ in range(reps)]
                med = statistics.median(r["fluid_steps_per_s"] for r in runs)
                r0 = runs[0]
                rows.append(dict(scene=label, kernel=kernel, threads=threads, fluid=r0["fluid"],
                                 particles=r0["particles"], pairs=r0["pairs"], steps=steps,
                                 median=med, lo=min(r["fluid_steps_per_s"] for r in runs),
                                 hi=max(r["fluid_steps_per_s"] for r in runs)))
                print(f"{label:16s} {kernel:9s} {threads} thr: {med / 1e6:.3f} M fluid-particle steps/s "
                      f"({med / threads / 1e6:.3f} per core)", flush=True)
    # compile time: cold (empty cache) and cached, cavity2d at its default resolution
    comp = {}
    with tempfile.TemporaryDirectory() as cache:
        for label in ("cold", "cached"):
            r = spawn("cavity2d", [], 2, 2, 1, cache_dir=cache)
            comp[label] = r["setup_s"] + r["first_s"] - 2 * r["per_step_s"]
            print(f"compile+load ({label}): {comp[label]:.1f} s", flush=True)
    write(rows, comp, sys.argv[1:])


def write(rows, comp, argv):
    import numba
    import numpy
    lines = ["# CPU performance", "",
             f"Regenerate: `.venv/bin/python benchmarks/cpu.py {' '.join(argv)}`".replace(" `", "`"), "",
             f"Machine: {platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
             f"(shared, so figures are medians of fresh processes); Python {platform.python_version()}, "
             f"numpy {numpy.__version__}, numba {numba.__version__}.", "",
             "Throughput counts fluid particles only (wall particles are extra work that the figure does not "
             "credit); one step is two evaluations of all stages (predictor-corrector).", "",
             "| scene | kernel | threads | fluid particles | all particles | neighbour pairs | M fluid-particle steps/s (min-max) | per core |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['kernel']} | {r['threads']} | {r['fluid']} | {r['particles']} | {r['pairs']} "
                     f"| {r['median'] / 1e6:.3f} ({r['lo'] / 1e6:.3f}-{r['hi'] / 1e6:.3f}) | {r['median'] / r['threads'] / 1e6:.3f} |")
    lines += ["", "numba compile (first run, empty cache) and cache load, cavity2d: "
              f"**{comp['cold']:.1f} s cold, {comp['cached']:.1f} s cached** (process start, imports, set-up and the "
              "first two steps, less two steady steps).", ""]
    DOC.parent.mkdir(parents=True, exist_ok=True)
    DOC.write_text("\n".join(lines))
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
