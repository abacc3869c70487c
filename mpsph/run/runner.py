"""A whole run: the time loop, the handlers after each step (mpsph.run.handlers, io.fields), stop criteria
and summary.json."""
import math
import os
import time

import numpy as np

from mpsph import __version__
from mpsph.core import provenance
from mpsph.core.particles import OLD_MIRROR
from mpsph.decomposition import comm as mpi
from mpsph.io import checkpoint
from mpsph.io import summary as summary_io
from mpsph.io.fields import FieldWriter
from mpsph.measures import flow
from mpsph.run.handlers import Checkpoints, Monitor, Progress, started_from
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
        old = int(np.count_nonzero(rows.kind == OLD_MIRROR))
        old = comm.allreduce(old) if comm.Get_size() > 1 else old
        if old:
            raise checkpoint.CheckpointError(
                f"checkpoint {path} holds {old} dummy particles behind its symmetry faces (mpsph "
                f"{head['version']}, revision {head['git_revision'][:7] or '?'}); this mpsph reflects the "
                "fluid through those faces instead: restart it with the revision that wrote it, or "
                "continue from it (initial.from_checkpoint)")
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
    prior = resume.head if resume is not None else {}
    if sim is None:
        comm = mpi.world()
        sim = (Simulation.resume(case, resume.rows, prior, comm) if resume
               else Simulation(case, comm=comm, start=start))
    made_by = provenance.stamp(sim.comm)
    if out_dir and sim.rank == 0:
        write_resolved(os.path.join(out_dir, RESOLVED_FILE), case, made_by)
    r = Run(case, sim, out_dir, prior, made_by)
    r.handlers(progress, max_walltime, started)
    r.loop()
    summary = r.summary(resumed=resume is not None)
    r.finish(summary, resume_command)
    if r.unstable is not None:
        raise r.unstable
    return summary


class Run:
    """One run's simulation, handlers and outcome, from the first step to summary.json."""

    def __init__(self, case, sim, out_dir, prior, made_by):
        self.case, self.sim, self.out_dir, self.prior, self.made_by = case, sim, out_dir, prior, made_by
        self.wall0 = time.perf_counter()
        # this run's parts (not the set-up's first rebuild)
        sim.timers = timers.Timers.of(case, sim.backend)
        self.fluid_steps = 0
        self.stopped_by = None
        self.unstable = None

    def handlers(self, progress, max_walltime, started):
        """The handlers, each on its own schedule after every step."""
        case, sim, out_dir, prior, rc = self.case, self.sim, self.out_dir, self.prior, self.case.model.run
        self.monitor = Monitor(case, prior)
        self.progress = Progress(progress and sim.rank == 0, rc.log_every, rc.end_time, rc.max_steps,
                                 (sim.step_count, sim.t))
        self.writer = self.ckpts = None
        if out_dir:
            self.writer = FieldWriter(out_dir, case, sim.comm, prior.get("frames", ()), self.made_by)
            self.ckpts = Checkpoints(out_dir, case, self.made_by, prior, self.wall0, self.progress)
        self.stops = StopRequests(sim.comm, out_dir, max_walltime, started)
        if out_dir:
            self.stops.clear_stop_file()
            self.stops.install()

    def _state(self):
        """What a checkpoint keeps beside the solver's own state."""
        return {**self.monitor.state(), "frames": self.writer.frames if self.writer else []}

    def loop(self):
        """Step until the run stops: its stop criterion, a steady state, a stop request, or an
        instability (on every rank, stability.check: kept for the summary, raised after it)."""
        sim, writer, ckpts, monitor = self.sim, self.writer, self.ckpts, self.monitor
        rc = self.case.model.run
        try:
            if writer and not writer.frames and writer.enabled:
                sim.refresh()
                writer.write(sim)    # the initial state
            while not monitor.steady and not _finished(rc, sim):
                t_step = time.perf_counter()
                sim.step((rc.end_time - sim.t) if rc.end_time is not None else math.inf)
                self.fluid_steps += sim.fluid.size
                writing = writer is not None and writer.due(sim.t)
                if writing or monitor.due(sim):
                    # the measures and the field files read the derived fields of the state held;
                    # the next step's first evaluation takes them as they are
                    sim.refresh()
                monitor.after_step(sim)
                if writing:
                    writer.write(sim)
                self.progress.update(sim.step_count, sim.t, sim.dt, monitor.label)
                if ckpts is None:
                    continue
                self.stopped_by, due = self.stops.check(time.perf_counter() - t_step, ckpts.due(sim))
                if self.stopped_by:
                    break
                if due and not monitor.steady:
                    saved = ckpts.save(sim, self._state())
                    self.stops.checkpoint_time = max(self.stops.checkpoint_time, saved)
            if ckpts is not None and (self.stopped_by or self.case.model.checkpoint.at_end):
                ckpts.save(sim, self._state())
        except Unstable as exc:
            self.unstable = exc
        finally:
            self.stops.uninstall()
            self.progress.close()

    def summary(self, resumed):
        """summary.json's figures: what ran, its outcome and cost, its histories, and the scene's
        own keys from its last measures."""
        case, sim, unstable = self.case, self.sim, self.unstable
        summary = {**self._identity(), **self._outcome(resumed), **self._cost(), **self._histories()}
        if unstable is None:     # the last measures, of the final state's derived fields
            sim.refresh()
            summary.update(kinetic_energy=flow.kinetic_energy(sim), max_speed=flow.max_speed(sim))
            # the scene's own keys, from its last measures and its history rows (they may refine the above)
            summary.update(case.scene.summary(case, case.scene.measure(sim), self.monitor.rows))
        summary["failed"] = case.scene.failures(summary)
        return summary

    def _identity(self):
        case, sim = self.case, self.sim
        ph = case.model.physics
        return {
            "case": case.name,
            "dim": case.dim,
            **self.made_by,
            "source": case.source,
            "overrides": case.overrides,
            "ranks": sim.nranks,
            "threads": _threads(),
            "particles": int(mpi.allsum(sim.comm, sim.p.n_own)),
            "fluid_particles": int(mpi.allsum(sim.comm, sim.fluid.size)),
            "imbalance": sim.balance.last_imbalance,
            "kernel": case.model.numerics.kernel,
            "flow": ph.flow,
            "Ra": ph.Ra,
            "Pr": ph.Pr,
            "Re": ph.Re,
            "dx": case.dx,
            "sound_speed": case.c,
            "case_resolved": case.resolved(),
        }

    def _outcome(self, resumed):
        sim, prior, unstable, stopped_by = self.sim, self.prior, self.unstable, self.stopped_by
        return {
            "steps": int(sim.step_count),
            "t_end": sim.t,
            "dt_last": sim.dt,
            "completed": stopped_by is None and unstable is None,
            "stopped_by": "unstable" if unstable else stopped_by,
            # what broke, where and when (stability.Unstable), for maps built from the summaries
            "unstable": {"message": str(unstable), **unstable.diagnosis} if unstable else None,
            "restarts": prior.get("restarts", -1) + 1 if resumed else 0,
            "resumed_from": prior.get("path"),
            "started_from": started_from(self.case, prior),
            "checkpoint": self.ckpts.path if self.ckpts else prior.get("path"),
            "steady": self.monitor.steady,
            # each quantity the steady test watches over its last window: mean and half its range
            "steady_window": self.monitor.window(),
            # the worst of each health value over the run's checks (mpsph.solver.health), with when
            # it was seen
            "health": self.monitor.health.state(),
        }

    def _cost(self):
        sim, writer, ckpts = self.sim, self.writer, self.ckpts
        wall = mpi.allmax(sim.comm, time.perf_counter() - self.wall0)
        fluid_steps = mpi.allsum(sim.comm, self.fluid_steps)
        out_time = mpi.allmax(sim.comm, writer.write_time) if writer else 0.0
        ckpt_time = mpi.allmax(sim.comm, ckpts.time if ckpts else 0.0)
        sim.timers.add("output", writer.write_time if writer else 0.0, writer.writes if writer else 0)
        sim.timers.add("checkpoints", ckpts.time if ckpts else 0.0, ckpts.count if ckpts else 0)
        return {
            "wall_time_s": wall,
            "wall_time_total_s": self.prior.get("wall_time_s", 0.0) + wall,
            "particle_steps_per_s": fluid_steps / wall if wall > 0 and fluid_steps else None,
            "output_files": writer.writes if writer else 0,
            "output_time_s": out_time,
            "checkpoints_written": ckpts.count if ckpts else 0,
            "checkpoint_time_s": ckpt_time,
            "io_share": (out_time + ckpt_time) / wall if wall > 0 else None,
            # each part of the step (mpsph.solver.timers): calls, seconds and share of the wall time,
            # costliest first
            "parts": timers.table(sim.comm, sim.timers, wall),
        }

    def _histories(self):
        case, monitor = self.case, self.monitor
        return {
            "monitored": case.scene.monitored(case),  # what monitor_history's third column is
            "monitor_history": [list(hv) for hv in monitor.history],
            # the scene's rows at each check, by named columns (mpsph.io.summary.history reads them)
            "history_columns": list(case.scene.history_columns(case)),
            "history": monitor.rows,
        }

    def finish(self, summary, resume_command):
        """summary.json, and the resume marker of a run that stopped early (removed otherwise)."""
        if self.out_dir is None or self.sim.rank != 0:
            return
        summary_io.write(os.path.join(self.out_dir, "summary.json"), summary)
        marker = os.path.join(self.out_dir, RESUME_FILE)
        if self.stopped_by:
            with open(marker, "w") as fh:
                fh.write((resume_command or "") + "\n")
        elif os.path.exists(marker):
            os.remove(marker)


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
