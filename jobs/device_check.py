"""The device check: what one GPU does with mpsph, measured in one short run, each result written to
OUT as it arrives (OUT/device_check.md to read, OUT/device_check.json to keep), so that a run cut
off still returns what it had.  Started by jobs/device_check.sh, which also makes the package
importable on a bare image.

    jobs/device_check.sh OUT                    # on a GPU machine: about 8 minutes on one H100
    NUMBA_ENABLE_CUDASIM=1 jobs/device_check.sh OUT --tiny    # every step at tiny sizes, simulated

Steps, in order (one that fails is recorded with its error and the next goes on; one that would
not fit in what is left of --budget is skipped and says so):
  environment   nvidia-smi, Python, numpy, numba, numba-cuda, the driver's and the runtime's CUDA
                versions, `mpsph info`
  host core     (started first, beside the rest) one host core on the largest layer, one timed step
  scenes        in this one process, benard3d_layer and cavity3d at about 1e4, 1e5 and 1e6 particles:
                build time, s per step (and by part, profiled), particle-steps and pair interactions
                per second, rebuilds per step, launches, allocations and reads per step, the GPU's
                memory in use against `mpsph check`'s estimate; the first scene's first step is
                the cold compile
  host costs    a launch and a blocking read, timed, and the host's share of a step they imply
  registers     registers, local and shared memory per thread of every kernel compiled
  bitwise       CPU against GPU after 50 steps of cavity3d (resolution 8) and droplet2d: equal, or
                the largest difference per field
  ranks         two ranks sharing the GPU against one (mpirun), bitwise
  fma           numerics.gpu_fma on (a process of its own): its speed at 1e5 and its difference
  warm compile  a second process with the first one's kernel cache: the warm compile
"""
import argparse
import gc
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("benard3d_layer", "cavity3d")
SIZES = (1e4, 1e5, 1e6)
BITWISE = (("cavity3d", ["geometry.resolution=8"]), ("droplet2d", []))
# --tiny: the same steps on scenes the simulator runs in seconds
TINY_SCENES = {"tgv2d": [12]}
TINY_BITWISE = (("tgv2d", ["geometry.resolution=12"]),)


def resolution_for(case_name, count):
    """The resolution whose lattice comes nearest `count` particles (counts grow with it)."""
    from mpsph.initial import lattice
    from mpsph.setup.case import load

    def n(res):
        return sum(lattice.kind_counts(load(ROOT / "cases" / f"{case_name}.toml",
                                             [f"geometry.resolution={res}"])).values())
    lo, hi = 8, 2001
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if n(mid) <= count else (lo, mid)
    return lo + 1 if abs(n(lo + 1) - count) < abs(n(lo) - count) else lo


def simulation(case_name, sets, backend="cuda"):
    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation
    return Simulation(load(ROOT / "cases" / f"{case_name}.toml", [*sets, f"numerics.backend={backend}"]))


def gathered(sim):
    """Every owned particle's fields on rank 0, rows by global id (None on the other ranks)."""
    from mpsph.core.particles import FIELDS
    sim.sync(everything=True)
    p, n = sim.p, sim.p.n_own
    parts = sim.comm.gather({f: np.array(getattr(p, f)[:n]) for f in FIELDS}, root=0)
    if parts is None:
        return None
    out = {f: np.concatenate([q[f] for q in parts]) for f in FIELDS}
    order = np.argsort(out["gid"])
    return {f: a[order] for f, a in out.items()}


def difference(a, b):
    """'bitwise' when every field is equal, else the largest relative difference per field."""
    worst = {}
    for f in a:
        x, y = a[f].astype(np.float64), b[f].astype(np.float64)
        if x.shape != y.shape:
            worst[f] = "shapes differ"
            continue
        scale = np.maximum(np.abs(x), np.abs(y))
        d = np.abs(x - y)[scale > 0] / scale[scale > 0]
        if d.size and d.max() > 0:
            worst[f] = float(d.max())
    return "bitwise" if not worst else worst


class Report:
    """The results so far, rewritten to OUT after each one."""

    def __init__(self, out, budget):
        self.out, self.budget, self.t0 = out, budget, time.perf_counter()
        self.results = {}
        self.out.mkdir(parents=True, exist_ok=True)

    def left(self):
        return self.budget - (time.perf_counter() - self.t0)

    def step(self, name, fn, need=0.0):
        if self.left() < need:
            self.results[name] = {"skipped": f"needs about {need:.0f} s, {self.left():.0f} s left"}
        else:
            t = time.perf_counter()
            try:
                self.results[name] = fn()
            except Exception as exc:        # recorded, and the next step goes on
                self.results[name] = {"error": f"{type(exc).__name__}: {str(exc).strip()[:800]}"}
            if isinstance(self.results[name], dict):
                self.results[name]["step_seconds"] = round(time.perf_counter() - t, 2)
        self.write()
        print(f"[{time.perf_counter() - self.t0:6.1f} s] {name}: "
              + json.dumps(self.results[name])[:300], flush=True)

    def write(self):
        (self.out / "device_check.json").write_text(json.dumps(self.results, indent=1, default=str) + "\n")
        lines = ["# mpsph device check", "", f"Host: {platform.node()}; made by jobs/device_check.sh", ""]
        for name, r in self.results.items():
            lines += [f"## {name}", "", "```", json.dumps(r, indent=1, default=str), "```", ""]
        (self.out / "device_check.md").write_text("\n".join(lines))


def environment():
    import numba
    out = {"python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__}
    try:
        import numba_cuda
        out["numba_cuda"] = numba_cuda.__version__
    except ImportError:
        out["numba_cuda"] = None
    if not numba.config.ENABLE_CUDASIM:
        from numba.cuda.cudadrv import driver, runtime
        out["driver_cuda"] = driver.driver.get_version()
        out["runtime_cuda"] = runtime.runtime.get_version()
    from mpsph.gpu import devices
    out["devices"] = devices.cuda_devices()[0]
    smi = shutil.which("nvidia-smi")
    out["nvidia_smi"] = (subprocess.run([smi], capture_output=True, text=True, timeout=30).stdout
                         if smi else "nvidia-smi not found")
    # (from another folder: in the checkout's root, -m would import its mpsph/, not the installed package)
    info = subprocess.run(
        [sys.executable, "-m", "mpsph.app.cli", "info"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tempfile.gettempdir(),
    )
    out["mpsph_info"] = info.stdout + info.stderr[-2000:]
    return out


def one_scene(case_name, res, steps, profiled):
    """A scene on the GPU in this process: its figures (see the module's docstring)."""
    from numba import cuda

    from mpsph.app import check
    from mpsph.gpu import stages as cuda_stages
    from mpsph.initial import lattice
    from mpsph.solver import timers
    ctx = cuda.current_context()
    free0 = ctx.get_memory_info().free
    t = time.perf_counter()
    sim = simulation(case_name, [f"geometry.resolution={res}"])
    built = time.perf_counter() - t
    t = time.perf_counter()
    sim.step()
    cuda_stages.synchronize()
    first = time.perf_counter() - t
    sim.step()
    counts, rebuilds = dict(cuda_stages.COUNTS), sim.rebuilds
    cuda_stages.synchronize()
    t = time.perf_counter()
    for _ in range(steps):
        sim.step()
    cuda_stages.synchronize()
    per_step = (time.perf_counter() - t) / steps
    per = {k: (cuda_stages.COUNTS[k] - counts[k]) / steps for k in counts}
    rebuilt = (sim.rebuilds - rebuilds) / steps
    used = free0 - ctx.get_memory_info().free      # (the simulator's memory is unbounded: nan)
    sim.timers = timers.Timers(sim.backend.wait)         # profiled: each part waits for its kernels
    for _ in range(profiled):
        sim.step()
    parts = {k: v / profiled for k, v in sorted(sim.timers.seconds.items(), key=lambda kv: -kv[1])}
    sim.sync(everything=True)
    pairs = int(sim.nl.n_near[sim.fluid].sum())
    evaluations = 1 if sim.case.model.numerics.integrator == "kdk" else 2
    n = int(sim.p.n_own)
    estimate = check.device_memory(sim.case, 1, lattice.kind_counts(sim.case))
    out = dict(
        resolution=res,
        particles=n,
        build_s=built,
        first_step_s=first,
        per_step_s=per_step,
        particle_steps_per_s=n / per_step,
        pair_interactions_per_s=pairs * evaluations / per_step,
        rebuilds_per_step=rebuilt,
        per_step=per,
        parts_profiled_s=parts,
        device_bytes_used=int(used) if np.isfinite(used) else None,
        device_bytes_estimated=int(estimate),
    )
    del sim
    gc.collect()
    getattr(ctx, "deallocations", None) and ctx.deallocations.clear()
    return out


def host_costs(case_name, res, per_step_counts, per_step_s, reps=200):
    """The host's time for one launch of the update kernel (one item) and one blocking read of the
    reductions, and the share of a step they imply for the step's counts."""
    from mpsph.gpu import stages as cuda_stages
    from mpsph.gpu.copies import Key
    from mpsph.sph import updates
    sim = simulation(case_name, [f"geometry.resolution={res}"])
    sim.step()
    one = sim.fluid[:1]
    U, C = sim.backend.copies.bundle("U", sim.update_arrays()), sim._factors(0.0, 0.0)
    items = sim.backend.copies.of(Key("items", "one"), one)
    cuda_stages.synchronize()
    t = time.perf_counter()
    for _ in range(reps):
        cuda_stages.update(updates.SPEED2, items, U, C)
    launch = (time.perf_counter() - t) / reps
    cuda_stages.synchronize()
    t = time.perf_counter()
    for _ in range(reps):
        sim.backend.reductions.take(updates.SPEED2, items, U, C)
        sim.backend.reductions.read()
    read = (time.perf_counter() - t) / reps - launch
    out = {"launch_s": launch, "read_s": read}
    for label, c in per_step_counts.items():
        host = c["launches"] * launch + c["reads"] * read
        out[f"host share of a step, {label}"] = host / per_step_s[label]
    return out


def registers():
    """Per kernel compiled in this process: registers, local and shared memory per thread."""
    import numba
    if numba.config.ENABLE_CUDASIM:
        return {"simulated": "the simulator compiles no kernel"}
    from numba.cuda.dispatcher import CUDADispatcher
    out = {}
    for d in [o for o in gc.get_objects() if isinstance(o, CUDADispatcher)]:
        if d.targetoptions.get("device"):
            continue
        for sig, k in d.overloads.items():
            name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
            key = name + (f" [{len(out)}]" if name in out else "")
            out[key] = {"registers": k.regs_per_thread, "local_bytes": k.local_mem_per_thread,
                        "shared_bytes": k.shared_mem_per_block}
    return out


def cpu_against_gpu(scenes, steps):
    """Each scene on both backends in this process: equal, or the largest differences."""
    out = {}
    for name, sets in scenes:
        sims = [simulation(name, sets, b) for b in ("cpu", "cuda")]
        for sim in sims:
            for _ in range(steps):
                sim.step()
        a, b = (gathered(s) for s in sims)
        out[f"{name} {' '.join(sets)}".strip()] = difference(a, b)
        np.savez(Path(os.environ["MPSPH_CHECK_TMP"]) / f"{name}.npz", **b)     # for the ranks and fma steps
    return out


def run_child(args, timeout, ranks=0):
    cmd = [sys.executable, str(Path(__file__).resolve()), *args]
    if ranks:
        launcher = shutil.which("mpirun") or shutil.which("mpiexec")
        if launcher is None:
            raise RuntimeError("no mpirun or mpiexec on this machine")
        cmd = [launcher, "--oversubscribe", "-n", str(ranks), *cmd]
    r = subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        timeout=timeout,
        # Python's copy of the environment: the C one carries what this process's MPI singleton set,
        # which an mpirun started from it would take for its own
        env=dict(os.environ),
        stdin=subprocess.DEVNULL,
    )
    if r.returncode:
        raise RuntimeError(r.stderr.strip()[-1500:] or "?")
    return json.loads(r.stdout.strip().splitlines()[-1])


def child(a):
    """The steps run in processes of their own (--child KIND ...)."""
    kind, case_name, sets = a.child[0], a.child[1], json.loads(a.child[2])
    if kind == "host":          # one host core, one timed step after one
        sim = simulation(case_name, sets, "cpu")
        sim.step()
        t = time.perf_counter()
        sim.step()
        print(json.dumps({"per_step_s": time.perf_counter() - t, "particles": int(sim.p.n_own)}))
    elif kind == "final":       # the state after a.steps steps, saved by rank 0
        sim = simulation(case_name, sets)
        t = time.perf_counter()
        sim.step()
        first = time.perf_counter() - t
        for _ in range(a.steps - 1):
            sim.step()
        state = gathered(sim)
        if state is not None:
            np.savez(a.save, **state)
            print(json.dumps({"first_step_s": first, "ranks": sim.nranks}))
    elif kind == "speed":       # s per step after two
        sim = simulation(case_name, sets)
        from mpsph.gpu import stages as cuda_stages
        sim.step()
        sim.step()
        cuda_stages.synchronize()
        t = time.perf_counter()
        for _ in range(a.steps):
            sim.step()
        cuda_stages.synchronize()
        print(json.dumps({"per_step_s": (time.perf_counter() - t) / a.steps, "particles": int(sim.p.n_own)}))


def compare_saved(path_a, path_b):
    a, b = np.load(path_a), np.load(path_b)
    return difference({k: a[k] for k in a.files}, {k: b[k] for k in b.files})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", type=Path, nargs="?", help="the folder the results go to")
    ap.add_argument("--tiny", action="store_true", help="tiny sizes, for the simulator "
                                                        "(tests/test_device_check.py)")
    ap.add_argument("--budget", type=float, default=450.0, help="seconds for the whole check (default 450)")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--steps", type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument("--save", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        return child(a)
    if a.out is None:
        ap.error("the results' folder OUT is required")
    # the states the steps compare, outside OUT (only the results go back from a device machine)
    tmp = Path(os.environ.get("MPSPH_CHECK_TMP") or tempfile.mkdtemp(prefix="mpsph-check."))
    os.environ["MPSPH_CHECK_TMP"] = str(tmp)
    tmp.mkdir(parents=True, exist_ok=True)
    rep = Report(a.out, a.budget)
    tiny = a.tiny
    if tiny:
        scenes = dict(TINY_SCENES)
        steps, profiled, bitwise, bit_steps, speed_steps = 1, 1, TINY_BITWISE, 2, 1
    else:
        scenes = {name: [resolution_for(name, n) for n in SIZES] for name in SCENES}
        steps, profiled, bitwise, bit_steps, speed_steps = 10, 3, BITWISE, 50, 10
    largest = next(iter(scenes))
    rep.step("environment", environment)
    host = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--child", "host", largest,
                             json.dumps([f"geometry.resolution={scenes[largest][-1]}"])],
                            env={**os.environ, "NUMBA_NUM_THREADS": "1"}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    figures = {}
    for name, resolutions in scenes.items():
        for res in resolutions:
            label = f"{name} r{res}"
            rep.step(f"scene {label}", lambda: one_scene(name, res, steps, profiled), need=20 if tiny else 40)
            if "per_step_s" in rep.results[f"scene {label}"]:
                figures[label] = rep.results[f"scene {label}"]
    cold = next(iter(figures.values()), {}).get("first_step_s")
    # the middle size of the first scene (1e5 particles): the host's share and the fma's speed there
    mid = [k for k in figures if k.startswith(largest)]
    mid = mid[min(1, len(mid) - 1)] if mid else None
    if mid:
        rep.step("host costs", lambda: host_costs(largest, figures[mid]["resolution"],
                                                  {k: v["per_step"] for k, v in figures.items()},
                                                  {k: v["per_step_s"] for k, v in figures.items()},
                                                  reps=20 if tiny else 200))
    rep.step("registers", registers)
    rep.step("bitwise", lambda: cpu_against_gpu(bitwise, bit_steps), need=30)
    name, sets = bitwise[0]
    one_rank = tmp / f"{name}.npz"
    two = tmp / f"{name}-2ranks.npz"

    def ranks():
        run_child(["--child", "final", name, json.dumps(sets), "--steps", str(bit_steps), "--save", str(two)],
                  max(30.0, rep.left() - 60), ranks=2)
        return {"2 ranks against 1": compare_saved(one_rank, two)}
    rep.step("ranks", ranks, need=40)

    def fma():
        # numerics.gpu_fma changes only the CUDA kernels, which are compiled in each process and never
        # filed in numba's disk cache: the child loads the CPU functions from the shared cache
        fused = tmp / f"{name}-fma.npz"
        run_child(["--child", "final", name, json.dumps([*sets, "numerics.gpu_fma=true"]), "--steps",
                   str(bit_steps), "--save", str(fused)], max(30.0, rep.left() - 30))
        out = {"difference after the steps": compare_saved(one_rank, fused)}
        if mid:
            s = run_child(
                [
                    "--child",
                    "speed",
                    largest,
                    json.dumps([f"geometry.resolution={figures[mid]['resolution']}",
                                "numerics.gpu_fma=true"]),
                    "--steps",
                    str(speed_steps),
                ],
                max(30.0, rep.left() - 20),
            )
            out.update({"scene": mid, "per_step_s": s["per_step_s"],
                        "speed against no fma": figures[mid]["per_step_s"] / s["per_step_s"]})
        return out
    rep.step("fma", fma, need=60)

    def warm():
        r = run_child(
            ["--child", "final", name, json.dumps(sets), "--steps", "1", "--save", str(tmp / "warm.npz")],
            max(30.0, rep.left() - 5),
        )
        return {"cold first step (the first scene, this process)": cold, "warm first step (a new process)":
                r["first_step_s"]}
    rep.step("warm compile", warm, need=30)

    def host_core():
        try:
            stdout, stderr = host.communicate(timeout=max(1.0, rep.left()))
        except subprocess.TimeoutExpired:
            host.kill()
            return {"error": "not done within the budget"}
        if host.returncode:
            return {"error": (stderr.strip().splitlines() or ["?"])[-1][:500]}
        r = json.loads(stdout.strip().splitlines()[-1])
        gpu = figures.get(f"{largest} r{scenes[largest][-1]}", {}).get("per_step_s")
        return {**r, "gpu_per_step_s": gpu, "gpu against one host "
                                            "core": r["per_step_s"] / gpu if gpu else None}
    rep.step("host core", host_core)
    print(f"wrote {a.out / 'device_check.md'} and device_check.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
