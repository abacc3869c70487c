"""The CUDA backend against the CPU backend, measured in one script on one machine.

    .venv/bin/python benchmarks/gpu.py                    # on a GPU machine -> docs/performance/gpu.md
    .venv/bin/python benchmarks/gpu.py --backends cpu1 cpu --sizes 2e4 --steps 3 --out /tmp/gpu.md

For each scene (Taylor-Green 2D, the 3D cavity, the Benard layer) and each particle count of
--sizes (the resolution whose lattice comes nearest to it), and with --largest the largest count
mpsph check's estimate fits on the GPU: one fresh process per backend, `cpu1` (the CPU loops on
one core), `cpu` (on every core), `cuda` (one rank on GPU 0) and `cuda2` (two ranks sharing
GPU 0, with mpirun).  A process builds the scene, takes two steps (compiling or loading the
kernels), then times --steps steps.  Figures: the time per step, particle-steps per second, and
pair interactions per second, the pairs within the kernel's support of the owned fluid
particles (the near lists of the rates stage) times the evaluations per step over the time per
step.  The CPU on one core at the larger counts takes a minute a step in 3D: --cpu1-max leaves
it out above a count.

Targets, on one H100-class GPU: at least 50 times one core of its host, at least
2e9 FP64 pair interactions per second in 3D, 1e7 particles per 80 GB card.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance" / "gpu.md"
SCENES = {"tgv2d": "Taylor-Green 2D", "cavity3d": "3D cavity", "benard3d_layer": "Benard layer 3D"}
BACKENDS = {"cpu1": ("cpu", 1, 0), "cpu": ("cpu", None, 0), "cuda": ("cuda", 1, 0), "cuda2": ("cuda", 1, 2)}


def resolution_for(case_name, count=None, fits=None):
    """(resolution, particles) of the lattice whose particle count comes nearest `count`, or with
    `fits`, of the finest one whose case `fits(case)` accepts (counts grow with the resolution)."""
    from mpsph.initial import lattice
    from mpsph.setup.case import load

    def at(res):
        case = load(ROOT / "cases" / f"{case_name}.toml", [f"geometry.resolution={res}"])
        return case, sum(lattice.kind_counts(case).values())

    ok = (lambda res: fits(at(res)[0])) if fits else (lambda res: at(res)[1] <= count)
    lo, hi = 8, 4001          # ok(lo) holds (or nothing does); the answer is the last res where it holds
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    if fits is None and abs(at(lo + 1)[1] - count) < abs(at(lo)[1] - count):
        lo += 1
    return lo, at(lo)[1]


def one(case_name, res, backend, steps):
    """Time one configuration in this process (on every rank of its job); rank 0 prints JSON."""
    from mpi4py import MPI

    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation
    comm = MPI.COMM_WORLD
    sim = Simulation(load(ROOT / "cases" / f"{case_name}.toml", [f"geometry.resolution={res}",
                                                                 f"numerics.backend={backend}"]))
    for _ in range(2):
        sim.step()
    comm.Barrier()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    comm.Barrier()
    per_step = (time.perf_counter() - t0) / steps
    sim.sync(everything=True)      # the number density's counts, which the CUDA backend keeps on the device
    pairs = comm.allreduce(int(sim.nl.n_near[sim.fluid].sum()))
    n = comm.allreduce(int(sim.p.n_own))
    evaluations = 1 if sim.case.model.numerics.integrator == "kdk" else 2
    if comm.Get_rank() == 0:
        print(json.dumps(dict(per_step_s=per_step, particles=n, pairs=pairs, evaluations=evaluations,
                              particle_steps_per_s=n / per_step, pairs_per_s=pairs * evaluations / per_step)))


def measure(case_name, res, name, steps, timeout):
    backend, threads, ranks = BACKENDS[name]
    env = dict(os.environ)
    env.pop("NUMBA_NUM_THREADS", None) if threads is None else env.update(NUMBA_NUM_THREADS=str(threads))
    cmd = [sys.executable, __file__, "--one", case_name, str(res), backend, str(steps)]
    if ranks:
        cmd = ["mpirun", "--oversubscribe", "-n", str(ranks), *cmd]
    try:
        r = subprocess.run(
            cmd, env=env, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
        )
    except subprocess.TimeoutExpired:
        return {"error": f"over {timeout} s"}
    if r.returncode:
        return {"error": (r.stderr.strip().splitlines() or ["?"])[-1][:200]}
    return json.loads(r.stdout.strip().splitlines()[-1])


def report(rows, a, gpu_line):
    cores = len(os.sched_getaffinity(0))
    lines = [
        "# The CUDA backend against the CPU backend",
        "",
        "Made by `benchmarks/gpu.py` ("
        + " ".join(
            ["--backends", *a.backends, "--sizes", *[f"{s:g}" for s in a.sizes], "--steps", str(a.steps)]
        )
        + (" --largest" if a.largest else "")
        + ").",
        "",
        f"Machine: {platform.node()}, {platform.processor() or platform.machine()}, {cores} cores; "
        f"{gpu_line}.",
        "",
        "`cpu1`: the CPU loops on one core; `cpu`: on every core; `cuda`: one rank on GPU 0; `cuda2`: "
        "two ranks sharing it. Pair interactions: the owned fluid's pairs within the kernel's support, "
        "times the evaluations per step, over the time per step. Each row is one fresh process, timed "
        f"over {a.steps} steps after two. Targets on one H100-class GPU: 50 times `cpu1`, 2e9 pair "
        "interactions/s in 3D. The device check (jobs/device_check.sh: compile times, the parts of a "
        "step, the host's share, registers, CPU against GPU and 2 ranks against 1, with and without "
        "numerics.gpu_fma) has not run on a GPU yet: not measured.",
        "",
        "| scene | particles | backend | s per step | particle-steps/s | pair interactions/s | against "
        "cpu1 |",
        "|---|---|---|---|---|---|---|",
    ]
    for (scene, n), by in rows.items():
        base = by.get("cpu1", {}).get("per_step_s")
        for name, m in by.items():
            if "error" in m:
                lines.append(f"| {SCENES[scene]} | {n:,} | {name} | {m['error']} | | | |")
                continue
            ratio = f"{base / m['per_step_s']:.1f}x" if base else ""
            lines.append(f"| {SCENES[scene]} | {n:,} | {name} | {m['per_step_s']:.4g} | "
                         f"{m['particle_steps_per_s']:.3g} | {m['pairs_per_s']:.3g} | {ratio} |")
    lines += ["", "## What the CUDA backend runs where", "",
              "Every stage, the integrator's updates, the dt limits' and the skin test's reductions, the "
              "stability check and the halo's copies run as CUDA kernels on the rank's device arrays "
              "(mpsph/solver/backends.py, mpsph/sph/updates.py), which hold the state for the whole run: in "
              "a step only the halo's blocks for other ranks cross to the host and back, for MPI. A rebuild "
              "runs there too: its decisions (the wrap, the owners, the ghosts' rows, the order in memory: "
              "mpsph/gpu/rebuild.py, with the host's own items of decomposition/decide.py), the moves of "
              "every field's rows and the neighbour build (mpsph/gpu/neighbours.py); only its blocks for "
              "other ranks (migrating particles, new ghosts) cross, as a step's do, and the counts that size "
              "arrays (on one rank under 1 KB a rebuild: tests/test_backends.py). A check, an output or a "
              "checkpoint copies back the fields and the outputs the device wrote since the last one, and "
              "the neighbour lists after a rebuild (the closest-pair and Nusselt measures read them), never "
              "the number density's within-support lists, which only the stages read "
              "(mpsph/gpu/copies.py, DEVICE_ONLY). Without a GPU, tests/test_ptx.py compiles every "
              "kernel to PTX for sm_80 and sm_90, and tests/test_backends.py runs every scene on both "
              "backends under numba-cuda's simulator: bitwise equal at every step, on 2 ranks as on 1, and "
              "across a restart from one backend to the other."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--one", nargs=4, metavar=("CASE", "RES", "BACKEND", "STEPS"), help=argparse.SUPPRESS)
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    ap.add_argument(
        "--sizes", nargs="+", type=float, default=[1e5, 1e6], help="particle counts (default 1e5 1e6)"
    )
    ap.add_argument("--largest", action="store_true", help="also the largest count that fits the GPU")
    ap.add_argument("--backends", nargs="+", default=list(BACKENDS), choices=list(BACKENDS))
    ap.add_argument("--steps", type=int, default=5, help="timed steps per configuration (default 5)")
    ap.add_argument(
        "--cpu1-max", type=float, default=2e5, help="largest count timed on one core (default 2e5)"
    )
    ap.add_argument("--timeout", type=float, default=300, help="seconds per configuration (default 300)")
    ap.add_argument("--out", type=Path, default=DOC)
    a = ap.parse_args(argv)
    if a.one:
        return one(a.one[0], int(a.one[1]), a.one[2], int(a.one[3]))
    from mpsph.app import check
    from mpsph.gpu import devices
    from mpsph.initial import lattice
    found, why = devices.cuda_devices()
    gpu_line = (f"GPU 0: {found[0][1]}, {found[0][3] / 2**30:.1f} GiB" if found
                else f"no GPU ({why}): not measured on a GPU yet")
    configs = [(s, resolution_for(s, count=n)) for s in a.scenes for n in a.sizes]
    if a.largest and found:
        fits = lambda case: check.device_memory(case, 1, lattice.kind_counts(case)) < 0.9 * found[0][3]  # noqa: E731
        configs += [(s, resolution_for(s, fits=fits)) for s in a.scenes]
    rows = {}
    for scene, (res, n) in configs:
        for name in a.backends:
            if name == "cpu1" and n > a.cpu1_max or name.startswith("cuda") and not found:
                continue
            m = measure(scene, res, name, a.steps, a.timeout)
            rows.setdefault((scene, n), {})[name] = m
            print(f"{scene} {n:,} {name}: " + (m["error"] if "error" in m else
                  f"{m['per_step_s']:.4g} s/step, {m['pairs_per_s']:.3g} pairs/s"), flush=True)
    a.out.write_text(report(rows, a, gpu_line))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    sys.exit(main())
