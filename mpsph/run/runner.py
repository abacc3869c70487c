"""A whole run: the time loop, the handlers after each step (mpsph.run.handlers, io.fields), stop criteria
and summary.json."""
import math
import os
import time

from mpsph import __version__
from mpsph.core import provenance
from mpsph.decomposition import comm as mpi
from mpsph.io import checkpoint
from mpsph.io import summary as summary_io
from mpsph.io.fields import FieldWriter
from mpsph.measures import flow
from mpsph.run.handlers import Checkpoints, Monitor, Progress
from mpsph.run.stopping import StopRequests
from mpsph.setup.case import RESTART_MUTABLE, restart_mismatch
from mpsph.solver import timers
from mpsph.solver.simulation import Simulation
from mpsph.solver.stability import Unstable

# written into the output folder when a run stops early: the command line that continues it
# (the restart chain in jobs/ resubmits while it exists)
RESUME_FILE = "RESUME"
# the case with every default explicit: `mpsph run OUT/case.resolved.toml` reproduces the run
RESOLVED_FILE = "case.resolved.toml"


class Resume:
    """Where a restarted run takes up: the checkpoint's rows (this rank's share) and header."""

    def __init__(self, rows, head):
        self.rows, self.head = rows, head


def find_checkpoint(case, spec, out_dir, comm, warn=print):
    """The checkpoint to restart from: `spec` is a path, or "latest" (the newest good one in
    out_dir/checkpoints, passing over damaged ones with a warning).  Raises CheckpointError when
    there is none, the one named is damaged, or it was written for different physics."""
    if spec == "latest":
        paths = checkpoint.listing(out_dir) if comm.Get_rank() == 0 else None
        paths = comm.bcast(paths, root=0) if comm.Get_size() > 1 else paths
        if not paths:
            raise checkpoint.CheckpointError("--restart latest: no checkpoint in "
                                             f"{checkpoint.folder(out_dir)}")
    else:
        if not os.path.isfile(spec):
            raise checkpoint.CheckpointError(f"--restart {spec}: no such file")
        paths = [spec]
    for k, path in enumerate(paths):
        try:
            rows, head = checkpoint.read(path, comm)
        except checkpoint.CheckpointError as exc:
            if spec != "latest":
                raise
            if comm.Get_rank() == 0:
                more = "; trying the one before" if k + 1 < len(paths) else ""
                warn(f"mpsph: warning: {exc}{more}")
            continue
        bad = restart_mismatch(head["case_json"], case)
        if bad:
            raise checkpoint.CheckpointError(
                f"checkpoint {path} was written for another case ({bad}); a restart may change only "
                f"{', '.join(RESTART_MUTABLE)}")
        if head["version"] != __version__ and comm.Get_rank() == 0:
            warn(f"mpsph: warning: checkpoint {path} was written by mpsph {head['version']}, this is "
                 f"{__version__}: the continuation may differ in the last bits from an unbroken run")
        return Resume(rows, head)
    raise checkpoint.CheckpointError(f"--restart latest: no usable checkpoint among {len(paths)} in "
                                     f"{checkpoint.folder(out_dir)}")


def run(case, out_dir=None, progress=True, sim=None, resume=None, max_walltime=None, started=None,
        resume_command=None, start=None):
    """Run a case to its stop criterion, or until asked to stop early (signals, a STOP file,
    `max_walltime` seconds since `started`), with field output and checkpoints in out_dir (none
    without it); write summary.json and return it.  A run that goes unstable writes its summary
    too ("completed": false, "unstable": the diagnosis) and raises stability.Unstable.
    `resume`: a Resume to continue from.
    `resume_command`: the command line that continues the run, printed when it stops early.
    `start`: a fresh run's fluid state (Simulation's)."""
    rc = case.model.run
    comm = sim.comm if sim is not None else mpi.world()
    prior = resume.head if resume is not None else {}
    if sim is None:
        sim = (
            Simulation.resume(case, resume.rows, prior, comm)
            if resume
            else Simulation(case, comm=comm, start=start)
        )
    root = sim.rank == 0
    made_by = provenance.stamp(comm)
    if out_dir and root:
        write_resolved(os.path.join(out_dir, RESOLVED_FILE), case, made_by)
    wall0 = time.perf_counter()
    sim.timers = timers.Timers.of(case, sim.backend)    # this run's parts (not the set-up's first rebuild)
    # the handlers, each on its own schedule after every step
    monitor = Monitor(case, prior)
    prog = Progress(progress and root, rc.log_every, rc.end_time, rc.max_steps, (sim.step_count, sim.t))
    writer = FieldWriter(out_dir, case, comm, prior.get("frames", ()), made_by) if out_dir else None
    ckpts = Checkpoints(out_dir, case, made_by, prior, wall0, prog) if out_dir else None
    stops = StopRequests(comm, out_dir, max_walltime, started)
    if out_dir:
        stops.clear_stop_file()
        stops.install()
    fluid_steps = 0
    stopped_by = None

    def state():   # what a checkpoint keeps beside the solver's own state
        return {**monitor.state(), "frames": writer.frames if writer else []}

    unstable = None
    try:
        if writer and not writer.frames and writer.enabled:
            sim.refresh()
            writer.write(sim)    # the initial state
        while not monitor.steady and not _finished(rc, sim):
            t_step = time.perf_counter()
            sim.step((rc.end_time - sim.t) if rc.end_time is not None else math.inf)
            fluid_steps += sim.fluid.size
            writing = writer is not None and writer.due(sim.t)
            if writing or monitor.due(sim):
                # the measures and the field files read the derived fields of the state held;
                # the next step's first evaluation takes them as they are
                sim.refresh()
            monitor.after_step(sim)
            if writing:
                writer.write(sim)
            prog.update(sim.step_count, sim.t, sim.dt, monitor.label)
            if ckpts is None:
                continue
            stopped_by, due = stops.check(time.perf_counter() - t_step, ckpts.due(sim))
            if stopped_by:
                break
            if due and not monitor.steady:
                stops.checkpoint_time = max(stops.checkpoint_time, ckpts.save(sim, state()))
        if ckpts is not None and (stopped_by or case.model.checkpoint.at_end):
            ckpts.save(sim, state())
    except Unstable as exc:     # on every rank (stability.check): its summary, then the error
        unstable = exc
    finally:
        stops.uninstall()
        prog.close()
    wall = mpi.allmax(sim.comm, time.perf_counter() - wall0)
    fluid_steps = mpi.allsum(sim.comm, fluid_steps)
    out_time = mpi.allmax(sim.comm, writer.write_time) if writer else 0.0
    ckpt_time = mpi.allmax(sim.comm, ckpts.time if ckpts else 0.0)
    sim.timers.add("output", writer.write_time if writer else 0.0, writer.writes if writer else 0)
    sim.timers.add("checkpoints", ckpts.time if ckpts else 0.0, ckpts.count if ckpts else 0)
    history = monitor.history
    summary = {
        "case": case.name,
        "dim": case.dim,
        **made_by,
        "source": case.source,
        "overrides": case.overrides,
        "ranks": sim.nranks,
        "threads": _threads(),
        "particles": int(mpi.allsum(sim.comm, sim.p.n_own)),
        "fluid_particles": int(mpi.allsum(sim.comm, sim.fluid.size)),
        "imbalance": sim.balance.last_imbalance,
        "steps": int(sim.step_count),
        "t_end": sim.t,
        "dt_last": sim.dt,
        "completed": stopped_by is None and unstable is None,
        "stopped_by": "unstable" if unstable else stopped_by,
        # what broke, where and when (stability.Unstable), for maps built from the summaries
        "unstable": {"message": str(unstable), **unstable.diagnosis} if unstable else None,
        "restarts": prior.get("restarts", -1) + 1 if resume else 0,
        "resumed_from": prior.get("path"),
        "started_from": case.model.initial.from_checkpoint,
        "checkpoint": ckpts.path if ckpts else prior.get("path"),
        "wall_time_s": wall,
        "wall_time_total_s": prior.get("wall_time_s", 0.0) + wall,
        "particle_steps_per_s": fluid_steps / wall if wall > 0 and fluid_steps else None,
        "output_files": writer.writes if writer else 0,
        "output_time_s": out_time,
        "checkpoints_written": ckpts.count if ckpts else 0,
        "checkpoint_time_s": ckpt_time,
        "io_share": (out_time + ckpt_time) / wall if wall > 0 else None,
        # each part of the step (mpsph.solver.timers): calls, seconds and share of the wall time,
        # costliest first
        "parts": timers.table(sim.comm, sim.timers, wall),
        "kernel": case.model.numerics.kernel,
        "flow": case.model.physics.flow,
        "Ra": case.model.physics.Ra,
        "Pr": case.model.physics.Pr,
        "Re": case.model.physics.Re,
        "dx": case.dx,
        "sound_speed": case.c,
        "steady": monitor.steady,
        # the worst of each health value over the run's checks (mpsph.solver.health), with when it was seen
        "health": monitor.health.state(),
        "monitored": case.scene.monitored(case),  # what monitor_history's third column is
        "monitor_history": [list(hv) for hv in history],
        # the scene's rows at each check, by named columns (mpsph.io.summary.history reads them)
        "history_columns": list(case.scene.history_columns(case)),
        "history": monitor.rows,
        "case_resolved": case.resolved(),
    }
    if unstable is None:     # the last measures, of the final state's derived fields
        sim.refresh()
        summary.update(kinetic_energy=flow.kinetic_energy(sim), max_speed=flow.max_speed(sim))
        # the scene's own keys, from its last measures and its history rows (they may refine the above)
        summary.update(case.scene.summary(case, case.scene.measure(sim), monitor.rows))
    if out_dir is not None and root:
        summary_io.write(os.path.join(out_dir, "summary.json"), summary)
        marker = os.path.join(out_dir, RESUME_FILE)
        if stopped_by:
            with open(marker, "w") as fh:
                fh.write((resume_command or "") + "\n")
        elif os.path.exists(marker):
            os.remove(marker)
    if unstable is not None:
        raise unstable
    return summary


def _finished(rc, sim):
    """run.max_steps or run.end_time reached (both count from the start of the run)."""
    return ((rc.max_steps is not None and sim.step_count >= rc.max_steps)
            or (rc.end_time is not None and sim.t >= rc.end_time * (1 - 1e-12)))


def write_resolved(path, case, made_by):
    """OUT/case.resolved.toml, written whole or not at all."""
    sets = " ".join(f"--set {k}={v}" for k, v in case.overrides.items())
    text = case.resolved_toml([f"{case.name}, resolved by {provenance.describe(made_by)} from {case.source}"
                               + (f" {sets}" if sets else ""),
                               "every default made explicit; `mpsph run` on this file reproduces the run"])
    summary_io.write_whole(path, text)


def _threads():
    import numba
    return int(numba.get_num_threads())
