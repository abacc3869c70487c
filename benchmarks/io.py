"""Parallel HDF5 I/O: field-output and checkpoint write times, checkpoint read+verify, collective
against independent MPI-IO, and the I/O share of run time at the default intervals.

    .venv/bin/python benchmarks/io.py            # -> docs/performance/io.md
    .venv/bin/python benchmarks/io.py --quick    # small scenes, one round; prints the report only

Write and read times: each round launches `mpirun -n P` for every rank count in turn; a launch
builds the cavity3d lattice of each size (each rank a slab of it: no solver, no neighbour lists),
then writes one field file (io.fields.FieldWriter, default fields) and one checkpoint
(io.checkpoint.write) in each MPI-IO mode, reads every checkpoint back (io.checkpoint.read,
checksums verified) and times a few solver steps of cavity3d for the run-time estimate.  The
files go to a temporary folder under /tmp, deleted at the end of each launch.  Run-time share: real
`mpsph run cases/cavity2d.toml` runs, interleaved over the rank counts, their summary.json.
Figures are medians over the rounds.
"""
import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median as med

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance" / "io.md"
CASE3D = str(ROOT / "cases" / "cavity3d.toml")
RANKS = (1, 2)
FULL = dict(sizes=[46, 100], step_res=30, steps=3, run_sets=["run.end_time=4"])
QUICK = dict(sizes=[16, 24], step_res=16, steps=1, run_sets=["run.end_time=0.2"])
WARMUP_RES = 8     # a first, untimed pass: numba cache load, MPI-IO set-up
ENV = dict(os.environ, NUMBA_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_btl_vader_single_copy_mechanism="none")


def one(folder, rnd, step_res, steps, sizes):
    """Inside `mpirun -n P`: JSON line with the I/O times of every size and mode, and a step time."""
    from types import SimpleNamespace

    import numpy as np
    from mpi4py import MPI

    from mpsph.core import provenance
    from mpsph.core.particles import FIELDS, FLUID
    from mpsph.initial import lattice
    from mpsph.io import checkpoint, fields
    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation
    comm = MPI.COMM_WORLD
    rank, size = comm.Get_rank(), comm.Get_size()
    modes = ["posix"] if size == 1 else ["collective", "independent"]
    if rnd % 2:
        modes.reverse()

    def timed(fn):
        comm.Barrier()
        t0 = time.perf_counter()
        out = fn()
        return comm.allreduce(time.perf_counter() - t0, op=MPI.MAX), out

    def raw(path, arrays):
        with open(path, "wb") as fh:
            for a in arrays:
                fh.write(np.ascontiguousarray(a).data)

    if rank == 0:
        os.makedirs(folder)
    records = []
    for res in [WARMUP_RES] + sizes:
        cases = {m: load(CASE3D, [f"geometry.resolution={res}", f"output.collective={m != 'independent'}"])
                 for m in modes}
        p = lattice.build(
            cases[modes[0]], keep=lambda x: np.clip(np.floor(x[:, -1] * size), 0, size - 1) == rank
        )
        fluid = comm.allreduce(int(np.count_nonzero(p.kind == FLUID)))
        everything = comm.allreduce(p.n_own)
        state = {"t": 0.0, "step": 0, "dt": 1e-3, "ranks": size, "boxes": np.zeros((size, 2, 3), np.int64),
                 "rebalances": 0, "next_balance": 0, "imbalance": 1.0}
        arrays = [getattr(p, name) for name in FIELDS]
        made_by = provenance.stamp(comm)   # what a run writes into its files, as it does
        for m in modes:   # files are kept to the end of the launch, as a run keeps its own
            base = os.path.join(folder, f"n{size}-{m}-{res}")
            # pre-warm: write and delete a scratch file larger than what follows, so that the timed
            # writes land in memory the guest has just recycled, not memory the hypervisor must back
            # afresh (on this VM about ten times slower, and which one a write gets is chance)
            raw(f"{base}-scratch{rank}.bin", arrays * 3)
            os.remove(f"{base}-scratch{rank}.bin")
            t_raw, _ = timed(lambda: raw(f"{base}-raw{rank}.bin", arrays))
            w = fields.FieldWriter(base, cases[m], comm, made_by=made_by)
            w.write(SimpleNamespace(p=p, t=0.0, step_count=0))
            t_fields = comm.allreduce(w.write_time, op=MPI.MAX)   # as the runner reports it
            t_ckpt, path = timed(lambda: checkpoint.write(base, comm, p, cases[m], state, 1, made_by, FIELDS,
                                                           collective=m != "independent"))
            b_fields = os.path.getsize(os.path.join(w.dir, fields.NAME.format(0)))
            b_ckpt = os.path.getsize(path)
            t_read, _ = timed(lambda: checkpoint.read(path, comm))
            if res != WARMUP_RES:
                records.append(dict(res=res, mode=m, fluid=fluid, particles=everything,
                                    raw=comm.allreduce(sum(a.nbytes for a in arrays)) / t_raw,
                                    fields=t_fields, fields_bytes=b_fields,
                                    ckpt=t_ckpt, ckpt_bytes=b_ckpt, read=t_read))
    comm.Barrier()
    if rank == 0:
        shutil.rmtree(folder)
    sim = Simulation(
        load(CASE3D, [f"geometry.resolution={step_res}", "parallel.rebalance_every=0"]), comm=comm
    )
    sim.step()
    sim.step()
    t_steps, _ = timed(lambda: [sim.step() for _ in range(steps)])
    step_particles = comm.allreduce(sim.p.n_own)
    if rank == 0:
        print(json.dumps(dict(ranks=size, io=records, step_s=t_steps / steps, step_particles=step_particles)))


def mpirun(n, args, timeout=900):
    out = subprocess.run(["mpirun", "--oversubscribe", "-n", str(n), *args], env=ENV, capture_output=True,
                         text=True, timeout=timeout, cwd=ROOT)
    if out.returncode != 0:
        raise RuntimeError(f"mpirun -n {n} {' '.join(args)}:\n{out.stderr[-3000:]}")
    return out.stdout


def real_run(n, folder, sets):
    """A cavity2d run with output and checkpoints at their defaults; its summary.json."""
    out = os.path.join(folder, f"run-n{n}")
    mpirun(
        n,
        [
            str(Path(sys.executable).parent / "mpsph"),
            "run",
            "cases/cavity2d.toml",
            "--out",
            out,
            "--quiet",
            *[f"--set={s}" for s in sets],
        ],
    )
    with open(os.path.join(out, "summary.json")) as fh:
        s = json.load(fh)
    shutil.rmtree(out)
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", nargs="+", help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    if a.one:
        folder, rnd, step_res, steps, *sizes = a.one
        return one(folder, int(rnd), int(step_res), int(steps), [int(s) for s in sizes])
    cfg = QUICK if a.quick else FULL
    reps = 1 if a.quick else a.repeats
    started = time.perf_counter()
    folder = tempfile.mkdtemp(prefix="mpsph-io-", dir="/tmp")
    try:
        launches, runs = [], []
        for rnd in range(reps):   # interleaved: every rank count in every round
            for n in RANKS:
                args = [os.path.join(folder, "io"), rnd, cfg["step_res"], cfg["steps"], *cfg["sizes"]]
                out = mpirun(n, [sys.executable, __file__, "--one", *map(str, args)])
                launches.append(json.loads(out.strip().splitlines()[-1]))
                print(f"round {rnd} n={n}: I/O done", flush=True)
        for rnd in range(reps):
            for n in RANKS:
                runs.append(real_run(n, folder, cfg["run_sets"]))
                print(f"round {rnd} n={n}: cavity2d run, io share {runs[-1]['io_share']:.2%}", flush=True)
        fs = filesystem(folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    text = report(launches, runs, cfg, fs, sys.argv[1:], time.perf_counter() - started)
    if a.quick:
        print(text)
    else:
        DOC.parent.mkdir(parents=True, exist_ok=True)
        DOC.write_text(text)
        print(f"wrote {DOC}")


def filesystem(path):
    """'device (type, mount point)' of the file system holding path, from /proc/mounts."""
    best = ("?", "?", "/")
    with open("/proc/mounts") as fh:
        for dev, mnt, typ, *_ in (line.split() for line in fh):
            if (path + "/").startswith(mnt.rstrip("/") + "/") and len(mnt) >= len(best[2]):
                best = (dev, typ, mnt)
    return f"{best[0]} ({best[1]}, mounted at {best[2]})"


def dt_max(case):
    """The largest step the solver's limits allow at rest (no velocity, no acceleration): fewer
    steps than a real run takes, so the estimated I/O share is an upper bound."""
    from mpsph.solver import timestep
    return min(timestep.limits(case, 0.0, 0.0).values())


def machine():
    import h5py
    import mpi4py
    from mpi4py import MPI

    cpu = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
        platform.processor(),
    )
    return (f"{platform.node()}, {cpu}, {len(os.sched_getaffinity(0))} cores, "
            f"{os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GiB RAM; "
            f"HDF5 {h5py.version.hdf5_version}, h5py {h5py.version.version} (mpi={h5py.get_config().mpi}), "
            f"{MPI.Get_library_version().splitlines()[0].split(',')[0]}, mpi4py "
            f"{mpi4py.__version__}, Python {platform.python_version()}")


def span(values):
    return f"{med(values):.3f} ({min(values):.3f}-{max(values):.3f})"


def share(n_out, t_out, n_steps, t_step, t_ckpt, wall_interval):
    """I/O share of a run: n_out field files, n_steps steps, a checkpoint per wall interval and one
    at the end; (share, hours of computing, checkpoints)."""
    compute = n_steps * t_step
    n_ckpt = math.floor(compute / wall_interval) + 1
    io = n_out * t_out + n_ckpt * t_ckpt
    return io / (compute + io), compute / 3600, n_ckpt


def report(launches, runs, cfg, fs, argv, elapsed):
    from mpsph.setup.case import load
    groups = {}
    for launch in launches:
        for r in launch["io"]:
            groups.setdefault((r["res"], launch["ranks"], r["mode"]), []).append(r)
    rounds = len(runs) // len(RANKS)
    lines = ["# Parallel HDF5 I/O", "",
             "Regenerate: `" + " ".join([".venv/bin/python", "benchmarks/io.py"] + list(argv)) + "`", "",
             f"Machine: {machine()}. Target folder: a temporary folder under /tmp on {fs}. "
             f"One numba thread per rank; {rounds} rounds, each launching every rank count in turn "
             f"(benchmark wall time {elapsed / 60:.1f} min).", "",
             "Scenes: the 3D heated cavity (cases/cavity3d.toml) at resolutions "
             + ", ".join(f"1/{s} ({s**3} fluid particles)" for s in cfg["sizes"])
             + ", the lattice as the solver builds it, each rank a slab of it. Field files hold the default "
             "fields (x, v, p, rho, T, gid, kind) of the fluid particles; checkpoints every per-particle "
             "field of every particle, walls included. On one rank HDF5 writes through its POSIX driver (as "
             "the code does), on two through MPI-IO in each mode (`output.collective`, "
             "`checkpoint.write(collective=...)`).",
             "", "Times are the slowest rank's, median of the rounds (min-max in brackets); MB = 10^6 bytes "
             "of file. A write time is what a run waits for: a field file reaches the page cache, a "
             "checkpoint the disk (the code forces it there before renaming it); files are kept to the end "
             "of each launch, as a run keeps its own. On this VM, filling memory the guest has not used "
             "lately (which the hypervisor must back afresh) is about ten times slower than filling recycled "
             "memory, and which one a write gets is chance; so before each mode every rank writes and "
             "deletes a scratch file three times its checkpoint data, and the timed writes land in recycled "
             "memory: the figures are the cost of HDF5 and MPI-IO, not of the hypervisor. The raw column is "
             "a plain write of each rank's checkpoint arrays to a file of its own just before, and 'of raw' "
             "the write rate over it (median of the per-round ratios); reads come from the page cache.", ""]
    for title, key, extra in (("Field output", "fields", False), ("Checkpoints", "ckpt", True)):
        lines += [f"## {title}", "",
                  "| scene | ranks | MPI-IO | fluid particles | all particles | file MB | write s | write "
                  "MB/s | raw MB/s | of raw" + (" | read+verify s | read MB/s |" if extra else " |"),
                  "|---|---|---|---|---|---|---|---|---|---" + ("|---|---|" if extra else "|")]
        for (res, n, mode), rs in sorted(groups.items()):
            mb = rs[0][f"{key}_bytes"] / 1e6
            t = [r[key] for r in rs]
            row = (f"| cavity3d 1/{res} | {n} | {mode} | {rs[0]['fluid']} | {rs[0]['particles']} | {mb:.1f} "
                   f"| {span(t)} | {mb / med(t):.0f} | {med([r['raw'] for r in rs]) / 1e6:.0f} "
                   f"| {med([mb * 1e6 / r[key] / r['raw'] for r in rs]):.2f} |")
            if extra:
                tr = [r["read"] for r in rs]
                row += f" {span(tr)} | {mb / med(tr):.0f} |"
            lines.append(row)
        lines.append("")
    for res in cfg["sizes"]:
        c, i = groups[(res, 2, "collective")], groups[(res, 2, "independent")]
        lines.append(f"Collective over independent, 2 ranks, 1/{res}: field write "
                     f"{med([a['fields'] / b['fields'] for a, b in zip(c, i)]):.2f}x, checkpoint write "
                     f"{med([a['ckpt'] / b['ckpt'] for a, b in zip(c, i)]):.2f}x the time (median of the "
                     "per-round ratios; below 1: collective is faster).")
    # real runs
    c2d = str(ROOT / "cases" / "cavity2d.toml")
    default2d = load(c2d, [])
    end, full_end = load(c2d, cfg["run_sets"]).model.run.end_time, default2d.model.run.end_time
    wall_iv = default2d.model.checkpoint.wall_interval
    sets = " ".join(f"--set {s}" for s in cfg["run_sets"])
    lines += ["", "## Share of run time at the default intervals", "",
              f"Measured: `mpirun -n P mpsph run cases/cavity2d.toml --out DIR {sets}` (default resolution "
              f"1/50, {runs[0]['fluid_particles']} fluid particles). The end time is cut to {end:g} to keep "
              "the benchmark short; the output interval keeps its default rule, end_time/100 = "
              f"{end / 100:g}, so the run writes its 101 field files in 1/{full_end / end:g} of the default "
              f"end time {full_end:g}: {full_end / end:g} times the output density of the shipped case. The "
              f"checkpoint comes once, at the end (the {wall_iv:g} s wall interval is not reached). From "
              "summary.json: share = (output_time_s + checkpoint_time_s) / wall_time_s (the time loop, "
              "without start-up); t_step = (wall_time_s - output_time_s - checkpoint_time_s) / steps.", "",
              "| ranks | steps | wall s | t_step ms | field files | output s | per file ms | checkpoints | "
              "checkpoint s | I/O share |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    measured, t_step2d, t_file2d, t_ck2d = {}, {}, {}, {}
    for n in RANKS:
        rs = [r for r in runs if r["ranks"] == n]
        measured[n] = med([r["io_share"] for r in rs])
        t_step2d[n] = med(
            [(r["wall_time_s"] - r["output_time_s"] - r["checkpoint_time_s"]) / r["steps"] for r in rs]
        )
        t_file2d[n] = med([r["output_time_s"] / r["output_files"] for r in rs])
        t_ck2d[n] = med([r["checkpoint_time_s"] for r in rs])
        lines.append(
            f"| {n} | {rs[0]['steps']} | {med([r['wall_time_s'] for r in rs]):.1f} | {1e3 * t_step2d[n]:.2f} "
            f"| {rs[0]['output_files']} | {med([r['output_time_s'] for r in rs]):.3f} | "
            f"{1e3 * t_file2d[n]:.1f} | {rs[0]['checkpoints_written']} | {t_ck2d[n]:.3f} | "
            f"{100 * measured[n]:.2f}% "
            f"({100 * min(r['io_share'] for r in rs):.2f}-{100 * max(r['io_share'] for r in rs):.2f}%) |"
        )
    # the shipped cases at their default end time, from the measured times
    big = cfg["sizes"][-1]
    case3d = load(CASE3D, [f"geometry.resolution={big}"])
    step_particles = launches[0]["step_particles"]
    lines += ["", f"Estimated for the shipped end time {full_end:g} (interval {default2d.output_interval:g}, "
              "both scenes): share = (N_out t_out + N_ckpt t_ckpt) / (N_steps t_step + N_out t_out + N_ckpt "
              f"t_ckpt), N_out = end_time/interval + 1 = {round(full_end / default2d.output_interval) + 1}, "
              "N_steps = end_time/dt_max with dt_max the solver's acoustic, viscous and diffusion limits at "
              "rest (the fewest steps a run can take: an upper bound on the share; it gives "
              f"{math.ceil(end / dt_max(load(c2d, cfg['run_sets'])))} steps for the measured runs above), "
              f"N_ckpt = floor(N_steps t_step / {wall_iv:g} s) + 1 (every {wall_iv:g} s of wall time and at "
              "the end; a steady-state stop only shortens the run in proportion). cavity2d: t_step, t_out "
              f"and t_ckpt of the measured runs. cavity3d 1/{big}: t_out and t_ckpt from the tables above "
              f"(collective on two ranks), t_step the step time of cavity3d 1/{cfg['step_res']} "
              f"({step_particles} particles, timed in the same launches, median) scaled by the particle "
              "count (walls included: their lighter work makes this an underestimate of t_step, so again an "
              "upper bound on the share).", "",
              "| scene | ranks | t_step s | N_steps | computing h | t_out s | t_ckpt s | N_ckpt | I/O share "
              "| headroom |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    rows = [("cavity2d 1/50", default2d, n, t_step2d[n], t_file2d[n], t_ck2d[n]) for n in RANKS]
    for n, mode in zip(RANKS, ("posix", "collective")):
        rs = groups[(big, n, mode)]
        t_step = (
            med([la["step_s"] for la in launches if la["ranks"] == n]) * rs[0]["particles"] / step_particles
        )
        rows.append(
            (
                f"cavity3d 1/{big}",
                case3d,
                n,
                t_step,
                med([r["fields"] for r in rs]),
                med([r["ckpt"] for r in rs]),
            )
        )
    estimated = []
    for label, case, n, t_step, t_out, t_ck in rows:
        run = case.model.run
        n_steps = math.ceil(run.end_time / dt_max(case))
        sh, hours, n_ck = share(round(run.end_time / case.output_interval) + 1, t_out, n_steps, t_step, t_ck,
                                case.model.checkpoint.wall_interval)
        estimated.append(sh)
        lines.append(f"| {label} | {n} | {t_step:.4g} | {n_steps} | {hours:.3g} | {t_out:.4f} | {t_ck:.4f} | "
                     f"{n_ck} | {100 * sh:.3f}% | {0.05 / 0.95 * (1 - sh) / sh:.0f}x |")
    worst = max(estimated)
    lines += ["", f"Over long runs the checkpoint share tends to t_ckpt / {wall_iv:g} s and the output share "
              "to t_out / (t_step x steps per interval); both fall as the resolution rises (steps per "
              "interval grow as 1/dx), so small scenes are the harder case. Headroom: how many times slower "
              "the writes could be before the share reached 5% (cold memory on this VM, a busy parallel "
              "file system). The default rule writes 101 files whatever the run's length, so a short run "
              "can exceed the target: the share is under 5% once the time loop runs longer than 19 x (101 "
              "t_out + t_ckpt), here "
              + ", ".join(f"{19 * (101 * t_file2d[n] + t_ck2d[n]):.0f} s on {n} "
                          f"rank{'s' * (n > 1)}" for n in RANKS)
              + f" for cavity2d 1/50 (the measured {end:g}-time-unit runs above: "
              + ", ".join(f"{100 * measured[n]:.1f}%" for n in RANKS) + ").", "",
              f"**Verdict: at the default intervals the shipped cases spend at most {100 * worst:.2f}% of "
              f"the run time on I/O (target under 5%): {'met' if worst < 0.05 else 'not met'}.**", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
