"""The `mpsph` command: run a case, check what it will cost, or report what this installation has."""
import argparse
import faulthandler
import functools
import os
import shlex
import signal
import sys
import time

STARTED = time.monotonic()   # --max-walltime counts from here
# kept back from a SLURM job's time left (--max-walltime slurm) for the job step's teardown
SLURM_TEARDOWN_S = 60.0

EXIT_BAD_INPUT = 2
EXIT_UNSTABLE = 3


@functools.cache
def _parser():
    """Built once: main() may be called many times in one process (building it costs 5 ms)."""
    ap = argparse.ArgumentParser(prog="mpsph", description="MPI-parallel SPH for thermal and bi-phase flows.")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case file", description="Run a case file (TOML).")
    r.add_argument("case", help="path to the case file, e.g. cases/cavity2d.toml")
    r.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key with a dotted name, e.g. --set physics.Ra=1e5 (repeatable)")
    r.add_argument("--out", default=None, metavar="DIR",
                   help="output folder: summary.json, case.resolved.toml, fields/ + fields.xdmf, "
                        "checkpoints/ (default: runs/<case name>; created with its missing parents)")
    r.add_argument("--threads", type=int, default=None, metavar="N",
                   help="numba threads per rank (default: NUMBA_NUM_THREADS, else the node's cores / its "
                        "ranks)")
    r.add_argument("--backend", choices=("cpu", "cuda"), default=None,
                   help="where the stages run, as --set numerics.backend=...: the CPU loops, or their CUDA "
                        "kernels on each rank's GPU (its local rank mod the node's GPUs; the `cuda` extra)")
    r.add_argument("--restart", default=None, metavar="latest|PATH",
                   help="continue from a checkpoint: the newest good one in OUT/checkpoints, or a file; "
                        "on any rank count; run.max_steps and run.end_time count from the start of the run")
    r.add_argument("--max-walltime", default=None, metavar="TIME",
                   help="checkpoint and exit cleanly before this much wall time has passed "
                        "(seconds, MM:SS, HH:MM:SS or D-HH:MM:SS; 'slurm': the time left to this SLURM job, "
                        "from squeue); SIGTERM, SIGUSR1 and a file OUT/STOP do the same")
    r.add_argument("--quiet", action="store_true", help="no progress output")
    r.add_argument("--profile", action="store_true",
                   help="as --set run.profile=true: summary.json's parts with the GPU's kernels in them (the "
                        "host waits for the device after every part)")
    c = sub.add_parser("check", help="validate a case and print what it will cost, without running it",
                       description="Validate a case file and print its derived numbers: sound speed, h, "
                                   "every dt limit and the one that binds, particles per phase and kind, "
                                   "steps to the end, memory per rank on --ranks ranks and the size of the "
                                   "output.  Starts no MPI, writes nothing; exit 0, or 2 with a one-line "
                                   "error.")
    c.add_argument("case", help="path to the case file")
    c.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key, as for run (repeatable)")
    c.add_argument(
        "--ranks", type=int, default=1, metavar="N", help="rank count to size the memory for (default 1)"
    )
    sub.add_parser("info", help="versions, MPI library, parallel HDF5, threads, CUDA devices")
    pl = sub.add_parser("plot", help="PNGs of an output folder's histories and a field frame",
                        description="Write OUT/plots/history.png (the histories of summary.json: the "
                                    "monitored quantity and the scene's own, such as Nu, kinetic energy, U*, "
                                    "deformation) and OUT/plots/fields.png (a field frame's T, speed and "
                                    "phase; 3D: the mid-planes z = 1/2 and y = 1/2).  No MPI; exit 0, or 2 "
                                    "with a one-line error.")
    pl.add_argument("out", help="the output folder of a run (mpsph run --out)")
    pl.add_argument("--frame", type=int, default=-1, metavar="K",
                    help="which field frame: its index, negative from the last (default -1, the last)")
    return ap


def _root():
    from mpi4py import MPI
    return MPI.COMM_WORLD.Get_rank() == 0


def _fail(msg, code):
    """An error every rank meets alike: reported once, by rank 0."""
    if _root():
        print(f"mpsph: error: {msg}", file=sys.stderr)
    return code


def _prepare_out(path):
    """Create the output folder with its missing parents (as mkdir -p does) and prove it
    writable, before any step runs; on failure, take away the folders it made."""
    missing, q = [], os.path.abspath(path)
    while not os.path.lexists(q):
        missing.append(q)
        q = os.path.dirname(q)
    made = []
    try:
        for q in reversed(missing):
            os.mkdir(q)
            made.append(q)
        probe = os.path.join(path, f".write-test-{os.getpid()}")
        with open(probe, "w"):
            pass
        os.remove(probe)
    except OSError as exc:
        for q in reversed(made):
            os.rmdir(q)
        raise OSError(f"output folder {path!r} cannot be created or is not writable: "
                      f"{exc.strerror}") from None


class _BadInput(Exception):
    """A one-line reason the command refuses its input (exit EXIT_BAD_INPUT, nothing written)."""


def cmd_run(args):
    from mpsph.gpu.backend import BackendError
    from mpsph.run.runner import run
    from mpsph.solver.stability import Unstable
    try:
        case = _case(args)
        from mpi4py import MPI
        comm = MPI.COMM_WORLD
        limit = _walltime_limit(args, comm)
        out = args.out or os.path.join("runs", case.name)
        _set_threads(args, comm)
        resume, start = _restart_or_start(case, args, out, comm)
        _prepare_out_everywhere(out, comm)
    except _BadInput as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    again = _resume_command(args.argv, out)
    try:
        s = run(case, out, progress=not args.quiet, resume=resume, max_walltime=limit, started=STARTED,
                resume_command=again, start=start)
    except Unstable as exc:
        return _fail(f"run unstable: {exc}", EXIT_UNSTABLE)
    except BackendError as exc:        # every rank meets it (backend.CUDA._check_memory)
        return _fail(str(exc), EXIT_BAD_INPUT)
    if _root():
        _report(case, s, out, again)
    return 0


def _case(args):
    """The case of `mpsph run`, with the command's options as overrides, checked."""
    from mpsph.gpu.backend import unavailable
    from mpsph.setup.case import CaseError, load
    sets = args.sets + ([f"numerics.backend={args.backend}"] if args.backend else [])
    sets += ["run.profile=true"] if args.profile else []
    try:
        case = load(args.case, sets)
    except CaseError as exc:
        raise _BadInput(str(exc)) from None
    problem = unavailable(case.model.numerics.backend)
    if problem:
        raise _BadInput(problem)
    if args.threads is not None and args.threads < 1:
        raise _BadInput(f"--threads: must be >= 1, got {args.threads}")
    return case


def _walltime_limit(args, comm):
    if args.max_walltime is None:
        return None
    limit, problem = _walltime(args.max_walltime, comm)
    if problem:
        raise _BadInput(f"--max-walltime: {problem}")
    return limit


def _set_threads(args, comm):
    import numba

    from mpsph.decomposition.comm import default_threads
    threads = args.threads if args.threads is not None else default_threads(comm)
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


def _restart_or_start(case, args, out, comm):
    """(the checkpoint a restart continues, a continuation's start): input too, so checked before
    anything is written."""
    from mpsph.io.checkpoint import CheckpointError
    from mpsph.run.runner import find_checkpoint
    if args.restart is not None:
        try:
            resume = find_checkpoint(case, args.restart, out, comm,
                                     warn=lambda m: print(m, file=sys.stderr, flush=True))
        except CheckpointError as exc:
            raise _BadInput(str(exc)) from None
        if _root():
            h = resume.head
            print(f"restart from {h['path']}: step {h['step']}, t = {h['t']:.6g}, written on {h['ranks']} "
                  f"rank(s), now {comm.Get_size()}", file=sys.stderr, flush=True)
        return resume, None
    if case.model.initial.from_checkpoint is None:
        return None, None
    from mpsph.initial.continuation import read
    try:
        start = read(case, comm)
    except CheckpointError as exc:
        raise _BadInput(str(exc)) from None
    if _root():
        print(f"start from {start.path}: step {start.step}, t = {start.t:.6g}, dx = {start.dx:.4g}, "
              f"fitted onto dx = {case.dx:.4g}", file=sys.stderr, flush=True)
    return None, start


def _prepare_out_everywhere(out, comm):
    problem = None
    if comm.Get_rank() == 0:
        try:
            _prepare_out(out)
        except OSError as exc:
            problem = str(exc)
    problem = comm.bcast(problem, root=0)
    if problem:
        raise _BadInput(problem)


def _report(case, s, out, again):
    """The command's last lines: where a run stopped early and how to resume it, else its result."""
    if s["stopped_by"]:
        print(f"{s['case']}: stopped by {s['stopped_by']} at step {s['steps']}, t = {s['t_end']:.6g}; "
              f"checkpoint {s['checkpoint']}")
        print(f"resume with: {again}")
        return
    rate = s["particle_steps_per_s"]
    line = (f"{s['case']}: {s['steps']} steps to t = {s['t_end']:.5g} in {s['wall_time_s']:.1f} s "
            + (f"({rate / 1e6:.3f} M particle-steps/s)" if rate else "(nothing left to do)"))
    line += case.scene.result(s)
    if s.get("failed"):
        line += "; FAILED: " + "; ".join(s["failed"])
    print(line)
    print(f"summary: {os.path.join(out, 'summary.json')}")


def _walltime(text, comm):
    """(seconds from STARTED, problem) for --max-walltime TIME or 'slurm' (the job's time left,
    asked of squeue by rank 0)."""
    from mpsph.run.stopping import parse_walltime, slurm_time_left
    limit, problem = None, None
    if text == "slurm":
        if comm.Get_rank() == 0:
            try:
                left = slurm_time_left()
                limit = None if left is None else time.monotonic() - STARTED + left - SLURM_TEARDOWN_S
            except ValueError as exc:
                problem = str(exc)
        return comm.bcast((limit, problem), root=0)
    try:
        return parse_walltime(text), None
    except ValueError:
        return None, f"expected seconds, MM:SS, HH:MM:SS, D-HH:MM:SS or slurm, got {text!r}"


def _resume_command(argv, out):
    """The command line that continues this run: the same, with --restart latest and the output
    folder named (mpirun and its options are the caller's)."""
    args, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ("--restart", "--out"):
            skip = True
            continue
        if a.startswith(("--restart=", "--out=")):
            continue
        args.append(a)
    return shlex.join(["mpsph", *args, "--out", out, "--restart", "latest"])


def cmd_check(args):
    """Validate and size a case; no MPI, nothing written."""
    from mpsph.app.check import report
    from mpsph.setup.case import CaseError, load
    try:
        case = load(args.case, args.sets)
    except CaseError as exc:
        return _refuse(exc)
    if args.ranks < 1:
        return _refuse(f"--ranks: must be >= 1, got {args.ranks}")
    lines = report(case, args.ranks)
    if case.model.initial.from_checkpoint is not None:   # input too
        from mpsph.initial.continuation import probe
        from mpsph.io.checkpoint import CheckpointError
        try:
            h = probe(case)
        except CheckpointError as exc:
            return _refuse(exc)
        lines.append(f"start: the fluid fitted from {h['path']} (step {h['step']}, t = {h['t']:.6g}, "
                     f"resolution {h['case_json']['geometry']['resolution']})")
    print("\n".join(lines))
    return 0


def _refuse(msg):
    """Bad input to a command without MPI: its one-line error, exit 2."""
    print(f"mpsph: error: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def cmd_plot(args):
    """PNGs of an output folder; no MPI."""
    from mpsph.app.plot import plot
    from mpsph.io.frames import NoFrames
    try:
        written = plot(args.out, args.frame)
    except NoFrames as exc:
        return _refuse(exc)
    print("\n".join(written))
    return 0


def cmd_info(_args):
    import platform

    import numba
    import numpy

    from mpsph.core import provenance
    print(provenance.describe(provenance.stamp()))
    print(f"python {platform.python_version()} ({sys.executable})")
    print(f"numpy {numpy.__version__}, numba {numba.__version__}")
    ranks = 1
    try:
        import mpi4py
        from mpi4py import MPI
        lib = MPI.Get_library_version().strip().splitlines()[0]
        ranks = MPI.COMM_WORLD.size
        print(f"mpi4py {mpi4py.__version__}; MPI library: {lib}; ranks in this job: {ranks}")
    except ImportError as exc:
        print(f"mpi4py: not importable ({exc})")
    try:
        import h5py
        print(f"h5py {h5py.__version__}, HDF5 {h5py.version.hdf5_version}, "
              f"parallel HDF5 (mpio): {'yes' if h5py.get_config().mpi else 'no'}")
    except ImportError as exc:
        print(f"h5py: not importable ({exc})")
    print(f"numba threads: {numba.get_num_threads()} of {numba.config.NUMBA_NUM_THREADS} "
          f"(layer {numba.config.THREADING_LAYER}); cores: {os.cpu_count()}")
    print(f"numba cache: {os.environ.get('NUMBA_CACHE_DIR')}")
    from mpsph.gpu import devices
    print("\n".join(devices.describe(ranks)))
    return 0


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    args.argv = argv
    if args.command == "run":
        # SIGUSR2 (mpirun forwards it to every rank) prints each rank's Python stack to stderr and
        # the run goes on: where a job that seems stuck is waiting, even inside an MPI call
        faulthandler.register(signal.SIGUSR2, all_threads=True)
        from mpsph.decomposition.comm import run_collectively
        return run_collectively(cmd_run, args)
    if args.command == "check":
        return cmd_check(args)
    if args.command == "plot":
        return cmd_plot(args)
    return cmd_info(args)


if __name__ == "__main__":
    sys.exit(main())
