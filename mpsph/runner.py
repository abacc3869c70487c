"""A whole run: the time loop with stop criteria, diagnostics checks, progress and summary.json."""
import math
import os
import sys
import time

import numpy as np

from . import __version__, diagnostics, drops, provenance
from .case import RESTART_MUTABLE, restart_mismatch
from .solver import Simulation
from .stopping import StopRequests
from mpsph.decomposition import comm as mpi
from mpsph.io import checkpoint
from mpsph.io import summary as summary_io
from mpsph.io.fields import FieldWriter

# written into the output folder when a run stops early: the command line that continues it
# (the restart chain in jobs/ resubmits while it exists)
RESUME_FILE = "RESUME"
# the case with every default explicit: `mpsph run OUT/case.resolved.toml` reproduces the run
RESOLVED_FILE = "case.resolved.toml"


class Progress:
    """A tqdm bar on a terminal, plain lines every `log_every` steps in a log."""

    def __init__(self, enabled, log_every, total_time, max_steps, start=(0, 0.0), stream=sys.stderr):
        self.enabled = enabled
        self.log_every = log_every
        self.total_time = total_time
        self.max_steps = max_steps
        self.fr0 = self.fraction(*start)   # done before this process (a restart), for the ETA
        self.stream = stream
        self.bar = None
        self.t0 = time.perf_counter()
        if enabled and stream.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=1000, file=stream, bar_format="{l_bar}{bar}| {remaining} left {postfix}")

    def fraction(self, step, t):
        fr = 0.0
        if self.total_time:
            fr = max(fr, t / self.total_time)
        if self.max_steps:
            fr = max(fr, step / self.max_steps)
        return min(fr, 1.0)

    def update(self, step, t, dt, extra):
        if not self.enabled:
            return
        fr = self.fraction(step, t)
        if self.bar is not None:
            self.bar.n = int(1000 * fr)
            self.bar.set_postfix_str(f"step {step} t={t:.4g} dt={dt:.3g} {extra}", refresh=False)
            self.bar.refresh()
        elif step % self.log_every == 0:
            el = time.perf_counter() - self.t0
            eta = el * (1 - fr) / (fr - self.fr0) if fr > self.fr0 else math.nan
            print(f"step {step:8d}  t {t:10.5g}  dt {dt:9.3g}  {extra}  ETA {_hms(eta)}",
                  file=self.stream, flush=True)

    def note(self, msg):
        """A line of news (a checkpoint written) that does not break the bar."""
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.write(msg, file=self.stream)
        else:
            print(msg, file=self.stream, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _hms(s):
    if not math.isfinite(s):
        return "--"
    s = int(s)
    return f"{s // 3600:d}:{s % 3600 // 60:02d}:{s % 60:02d}"


def is_steady(values, window, tol):
    """Steady when the means over the last three windows of `window` checks each differ from the
    next by less than `tol`, relative.  Comparing means is a drift test that particle noise does
    not defeat; asking it of two consecutive pairs keeps it from firing at the turning point of a
    slow oscillation (seen at Ra 1e4: a pair of windows straddling the minimum looks flat)."""
    if len(values) < 3 * window:
        return False
    m = [float(np.mean(values[len(values) - (k + 1) * window:len(values) - k * window])) for k in range(3)]
    return abs(m[0] - m[1]) <= tol * abs(m[0]) and abs(m[1] - m[2]) <= tol * abs(m[0])


def measure(sim):
    """The scene's diagnostics: the cavity's Nusselt numbers and velocity maxima, a drop's
    position, velocity, shape and pressure jump; None for other scenes."""
    if diagnostics.is_cavity(sim.case):
        return diagnostics.cavity(sim)
    if sim.case.biphase:
        return drops.measure(sim)
    return None


def monitor_value(sim, diag):
    """The quantity of the steady-state test and the progress line: Nu-bar in a cavity, U* of a
    migrating drop, else the kinetic energy."""
    if diag is not None and "nu_mean" in diag:
        return diag["nu_mean"]
    if diag is not None and sim.case.sigma_T != 0.0:
        return diag["u_star"]
    return diagnostics.kinetic_energy(sim)


def drop_row(t, m):
    """One row of a drop's history: t, centroid, velocity, U*, deformation, dp, largest |v|."""
    return [t, *m["centroid"], *m["velocity"], m["u_star"], m["deformation"], m["dp_measured"], m["v_spurious_max"]]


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
            raise checkpoint.CheckpointError(f"--restart latest: no checkpoint in {checkpoint.folder(out_dir)}")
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
                f"the sections {', '.join(RESTART_MUTABLE)}")
        if head["version"] != __version__ and comm.Get_rank() == 0:
            warn(f"mpsph: warning: checkpoint {path} was written by mpsph {head['version']}, this is "
                 f"{__version__}: the continuation may differ in the last bits from an unbroken run")
        return Resume(rows, head)
    raise checkpoint.CheckpointError(f"--restart latest: no usable checkpoint among {len(paths)} in "
                                     f"{checkpoint.folder(out_dir)}")


def run(case, out_dir=None, progress=True, sim=None, resume=None, max_walltime=None, started=None,
        resume_command=None):
    """Run a case to its stop criterion, or until asked to stop early (signals, a STOP file,
    `max_walltime` seconds since `started`), with field output and checkpoints in out_dir (none
    without it); write summary.json and return it.  `resume`: a Resume to continue from.
    `resume_command`: the command line that continues the run, printed when it stops early."""
    rc = case.model.run
    comm = sim.comm if sim is not None else mpi.world()
    prior = resume.head if resume is not None else {}
    if sim is None:
        sim = Simulation.resume(case, resume.rows, prior, comm) if resume else Simulation(case, comm=comm)
    root = sim.rank == 0
    cavity = diagnostics.is_cavity(case)
    drop_history = [list(r) for r in np.asarray(prior.get("drop_history", np.zeros((0, 0)))).tolist()]
    prog = Progress(progress and root, rc.log_every, rc.end_time, rc.max_steps, (sim.step_count, sim.t))
    history = [tuple(h) for h in np.asarray(prior.get("history", np.zeros((0, 3)))).tolist()]
    steady = bool(prior.get("steady", False))
    made_by = provenance.stamp(comm)
    if out_dir and root:
        write_resolved(os.path.join(out_dir, RESOLVED_FILE), case, made_by)
    writer = FieldWriter(out_dir, case, comm, prior.get("frames", ()), made_by) if out_dir else None
    stops = StopRequests(comm, out_dir, max_walltime, started)
    if out_dir:
        stops.clear_stop_file()
        stops.install()
    ck = case.model.checkpoint
    ckpt_time, ckpt_count, last_ckpt_wall = 0.0, 0, time.monotonic()
    diag = None
    wall0 = time.perf_counter()
    fluid_steps = 0
    extra = ""
    stopped_by = None
    ckpt_path = prior.get("path")

    saved_step = prior.get("step")

    def save():
        nonlocal ckpt_time, ckpt_count, last_ckpt_wall, ckpt_path, saved_step
        if saved_step == sim.step_count:
            return
        saved_step = sim.step_count
        t0 = time.perf_counter()
        # the slowest rank's wall time: the state is a file attribute, and parallel HDF5 needs
        # every rank to write the same value (rank-local clocks differ in the last digits)
        wall_so_far = mpi.allmax(sim.comm, time.perf_counter() - wall0)
        state = {**sim.state(), "history": np.asarray(history, dtype=np.float64).reshape(-1, 3),
                 "drop_history": np.asarray(drop_history, dtype=np.float64),
                 "steady": steady, "frames": writer.frames if writer else [],
                 "wall_time_s": prior.get("wall_time_s", 0.0) + wall_so_far,
                 "restarts": prior.get("restarts", -1) + 1}
        ckpt_path = checkpoint.write(out_dir, comm, sim.p, case, state, ck.keep, made_by,
                                     pause=float(os.environ.get("MPSPH_CHECKPOINT_PAUSE", 0) or 0))
        dt_write = time.perf_counter() - t0
        ckpt_time += dt_write
        ckpt_count += 1
        stops.checkpoint_time = max(stops.checkpoint_time, dt_write)
        last_ckpt_wall = time.monotonic()
        prog.note(f"checkpoint {ckpt_path} at step {sim.step_count} ({dt_write:.2f} s)")

    try:
        if writer and not writer.frames and writer.enabled:
            writer.write(sim)    # the initial state
        while not steady:
            if rc.max_steps is not None and sim.step_count >= rc.max_steps:
                break
            if rc.end_time is not None and sim.t >= rc.end_time * (1 - 1e-12):
                break
            t_step = time.perf_counter()
            dt_max = (rc.end_time - sim.t) if rc.end_time is not None else math.inf
            sim.step(dt_max)
            fluid_steps += sim.fluid.size
            if sim.step_count % rc.check_every == 0:
                diag = measure(sim)
                mon = monitor_value(sim, diag)
                history.append((sim.step_count, sim.t, mon))
                if case.biphase:
                    drop_history.append(drop_row(sim.t, diag))
                extra = (f"Nu {mon:.4f}" if cavity else f"U* {mon:.4f}" if case.sigma_T != 0.0
                         else f"KE {mon:.4g}")
                if rc.steady_tol > 0 and is_steady([hv[2] for hv in history], rc.steady_window, rc.steady_tol):
                    steady = True
            if writer and writer.due(sim.t):
                writer.write(sim)
            prog.update(sim.step_count, sim.t, sim.dt, extra)
            if not out_dir:
                continue
            due = (time.monotonic() - last_ckpt_wall >= ck.wall_interval
                   or (ck.every_steps is not None and sim.step_count % ck.every_steps == 0))
            stopped_by, due = stops.check(time.perf_counter() - t_step, due)
            if stopped_by:
                break
            if due and not steady:
                save()
        if out_dir and (stopped_by or ck.at_end):
            save()
    finally:
        stops.uninstall()
        prog.close()
    wall = mpi.allmax(sim.comm, time.perf_counter() - wall0)
    fluid_steps = mpi.allsum(sim.comm, fluid_steps)
    out_time = mpi.allmax(sim.comm, writer.write_time) if writer else 0.0
    ckpt_time = mpi.allmax(sim.comm, ckpt_time)
    diag = measure(sim)
    dropd = diag if case.biphase else None
    if not cavity:
        diag = None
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
        "completed": stopped_by is None,
        "stopped_by": stopped_by,
        "restarts": prior.get("restarts", -1) + 1 if resume else 0,
        "resumed_from": prior.get("path"),
        "checkpoint": ckpt_path,
        "wall_time_s": wall,
        "wall_time_total_s": prior.get("wall_time_s", 0.0) + wall,
        "particle_steps_per_s": fluid_steps / wall if wall > 0 and fluid_steps else None,
        "output_files": writer.writes if writer else 0,
        "output_time_s": out_time,
        "checkpoints_written": ckpt_count,
        "checkpoint_time_s": ckpt_time,
        "io_share": (out_time + ckpt_time) / wall if wall > 0 else None,
        "kernel": case.model.numerics.kernel,
        "flow": case.model.physics.flow,
        "Ra": case.model.physics.Ra,
        "Pr": case.model.physics.Pr,
        "Re": case.model.physics.Re,
        "dx": case.dx,
        "sound_speed": case.c,
        "nu_hot": diag["nu_hot"] if diag else None,
        "nu_cold": diag["nu_cold"] if diag else None,
        "nu_mean": diag["nu_mean"] if diag else None,
        "u_max": diag["u_max"] if diag else None,
        "u_max_y": diag["u_max_y"] if diag else None,
        "v_max": diag["v_max"] if diag else None,
        "v_max_x": diag["v_max_x"] if diag else None,
        "kinetic_energy": diagnostics.kinetic_energy(sim),
        "max_speed": diagnostics.max_speed(sim),
        "steady": steady,
        "nu_local_hot": diag["nu_hot_y"].tolist() if diag else None,    # [y, Nu(y)] rows
        "nu_local_cold": diag["nu_cold_y"].tolist() if diag else None,
        "nu_hot_midplane": diag.get("nu_hot_mid") if diag else None,
        "monitor_history": [list(hv) for hv in history],
        "case_resolved": case.resolved(),
    }
    if dropd is not None:
        d = case.dim
        summary.update({
            "Re": case.model.physics.Re, "Ca": case.model.physics.Ca, "Ma": case.model.physics.Ma,
            "ratios": case.model.physics.ratios.model_dump(), "radius": case.radius,
            "R_over_dx": case.radius / case.dx, "sigma0": case.sigma0, "sigma_T": case.sigma_T,
            "sharpness": case.model.numerics.sharpness, "curvature": case.model.numerics.curvature,
            "curvature_passes": case.model.numerics.curvature_passes,
            "dp_measured": dropd["dp_measured"], "dp_laplace": dropd["dp_laplace"],
            "dp_error": dropd["dp_measured"] / dropd["dp_laplace"] - 1.0 if dropd["dp_laplace"] else None,
            "v_spurious_max": dropd["v_spurious_max"], "centroid": dropd["centroid"], "velocity": dropd["velocity"],
            "u_star": dropd["u_star"], "deformation": dropd["deformation"],
            "u_star_history": [[r[0], r[2 * d + 1]] for r in drop_history],
            "drop_history_columns": ["t"] + [f"c{a}" for a in "xyz"[:d]] + [f"v{a}" for a in "xyz"[:d]]
                                    + ["u_star", "deformation", "dp_measured", "v_max"],
            "drop_history": drop_history,
        })
        if case.model.geometry.drop.semi_axes is not None:    # released deformed: its oscillation
            rho_o, rho_d = case.rho0_ph
            summary.update({"period_lamb": drops.lamb_period(d, case.sigma0, case.radius, rho_d, rho_o),
                            "periods": drops.oscillation_periods([r[0] for r in drop_history],
                                                                 [r[2 * d + 2] for r in drop_history])})
    if out_dir is not None and root:
        summary_io.write(os.path.join(out_dir, "summary.json"), summary)
        marker = os.path.join(out_dir, RESUME_FILE)
        if stopped_by:
            with open(marker, "w") as fh:
                fh.write((resume_command or "") + "\n")
        elif os.path.exists(marker):
            os.remove(marker)
    return summary


def write_resolved(path, case, made_by):
    """OUT/case.resolved.toml, written whole or not at all."""
    sets = " ".join(f"--set {k}={v}" for k, v in case.overrides.items())
    text = case.resolved_toml([f"{case.name}, resolved by {provenance.describe(made_by)} from {case.source}"
                               + (f" {sets}" if sets else ""),
                               "every default made explicit; `mpsph run` on this file reproduces the run"])
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _threads():
    import numba
    return int(numba.get_num_threads())
