"""What a run does after each step, each on its own schedule: progress output (every step, a
line every run.log_every steps in a log), the monitor (the scene's measures every
run.check_every steps, the history of the monitored quantity, the steady-state test) and
checkpoints (every checkpoint.wall_interval seconds or checkpoint.every_steps steps).  Field
output is io.fields.FieldWriter; stop requests are mpsph.run.stopping.  Measures read the state;
the runner alone advances it."""
import math
import os
import sys
import time

import numpy as np

from mpsph.core.particles import checkpoint_fields
from mpsph.decomposition import comm as mpi
from mpsph.io import checkpoint
from mpsph.solver.health import Health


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


def drift(values, window):
    """The drift test's figures over the last three windows of `window` checks, newest first:
    the two differences of consecutive window means and, for each, the standard error of that
    difference (each window's sample standard deviation over sqrt(window), in quadrature); None
    before three whole windows.  A steady trend of d per window adds only about 0.09 d to a
    window of 10 checks' standard error, so a trend cannot pass for its own noise."""
    if len(values) < 3 * window:
        return None
    v = np.asarray(values, dtype=np.float64)
    wins = [v[len(v) - (k + 1) * window:len(v) - k * window] for k in range(3)]
    m = [float(w.mean()) for w in wins]
    se = [float(w.std(ddof=1)) / math.sqrt(window) for w in wins]
    return {"mean": m[0], "diffs": (m[0] - m[1], m[1] - m[2]),
            "stderr": (math.hypot(se[0], se[1]), math.hypot(se[1], se[2])), "window_stderr": se[0]}


# how many standard errors of a difference of window means a drift may be and still count as noise
NOISE_SE = 2.0
# a quantity whose newest window mean its samples give to no better than this (the standard error
# relative to the mean) is not resolved by them, and its noise excuses no drift: Nu - 1 of a Benard
# layer still conducting, 9e-5 known to 8%, grows 18% a window inside twice its noise
NOISE_RESOLVED = 0.01


def is_steady(values, window, tol):
    """Steady when each of the two differences of consecutive window means (drift) is below
    tol relative, or below NOISE_SE standard errors of that difference: a drift the particle
    noise does not let one tell from zero, in a quantity its samples resolve (bounds).  Comparing
    means of windows is a drift test noise does not defeat; asking it of two consecutive pairs
    keeps it from firing at the turning point of a slow oscillation (seen at Ra 1e4: a pair of
    windows straddling the minimum looks flat)."""
    d = drift(values, window)
    return d is not None and all(abs(diff) <= b for diff, b in zip(d["diffs"], bounds(d, tol)))


def bounds(d, tol):
    """The bound is_steady holds each of drift()'s differences `d` to: tol relative to the newest
    window mean, or NOISE_SE standard errors of the difference, whichever is larger; tol alone
    where the newest window's standard error exceeds NOISE_RESOLVED of its mean."""
    strict = tol * abs(d["mean"])
    if d["window_stderr"] > NOISE_RESOLVED * abs(d["mean"]):
        return (strict, strict)
    return tuple(max(strict, NOISE_SE * se) for se in d["stderr"])


class Monitor:
    """Every run.check_every steps: the scene's measures (which only read the state), its
    monitored quantity (summed exactly, so the same on any rank count) into `history`, the
    scene's history row into `rows`, the worst of the health values (mpsph.solver.health) and the
    steady-state test, which every watched quantity must pass (series)."""

    def __init__(self, case, prior):
        self.case = case
        self.scene = case.scene
        self.rc = case.model.run
        self.history = [tuple(h) for h in np.asarray(prior.get("history", np.zeros((0, 3)))).tolist()]
        # "drop_history": the name a checkpoint of mpsph 0.2.0 gave the rows
        rows = prior.get("scene_history", prior.get("drop_history", np.zeros((0, 0))))
        self.columns = self.scene.history_columns(case)
        # a checkpoint of a version with fewer columns: those added since (at the end) are nan there
        width = len(self.columns)
        self.rows = [r + [math.nan] * (width - len(r)) for r in np.asarray(rows).tolist()]
        self.watched = self.scene.steady_columns(case)
        self.steady = bool(prior.get("steady", False))
        self.health = Health(prior.get("health"))
        self.label = ""      # for the progress line

    def due(self, sim):
        return sim.step_count % self.rc.check_every == 0

    def after_step(self, sim):
        rc = self.rc
        if not self.due(sim):
            return
        diag = self.scene.measure(sim)
        mon, self.label = self.scene.monitor(sim, diag)
        self.history.append((sim.step_count, sim.t, mon))
        row = self.scene.history_row(sim, diag)
        if row is not None:
            self.rows.append(row)
        self.health.after_check(sim)
        if rc.steady_tol > 0 and self.all_steady():
            self.steady = True

    def all_steady(self):
        """Whether every watched quantity (series) passes is_steady."""
        rc = self.rc
        return all(is_steady(v, rc.steady_window, rc.steady_tol) for v in self.series().values())

    def series(self):
        """{name: values at every check} of what the steady-state test watches: the monitored
        quantity ("monitored") and the scene's steady columns."""
        out = {"monitored": [h[2] for h in self.history]}
        for name in self.watched:
            k = self.columns.index(name)
            out[name] = [r[k] for r in self.rows]
        return out

    def window(self):
        """{name: figures} of each watched quantity over the last run.steady_window checks: mean,
        spread (half the range) and the standard error of the mean, and once there are three
        windows the relative drift of the newest window mean from the one before and the bound the
        test held it to (mpsph.run.handlers.is_steady); {} before a whole window."""
        w, tol = self.rc.steady_window, self.rc.steady_tol
        out = {}
        for name, values in self.series().items():
            if len(values) < w:
                continue
            last = np.asarray(values[-w:], dtype=np.float64)
            fig = {"mean": float(last.mean()), "spread": float(0.5 * (last.max() - last.min())),
                   "stderr": float(last.std(ddof=1)) / math.sqrt(w)}
            d = drift(values, w)
            if d is not None and d["mean"] != 0:
                fig["drift"] = d["diffs"][0] / abs(d["mean"])
                fig["bound"] = bounds(d, tol)[0] / abs(d["mean"])
            out[name] = fig
        return out

    def state(self):
        """What a checkpoint keeps of it."""
        return {"history": np.asarray(self.history, dtype=np.float64).reshape(-1, 3),
                "scene_history": np.asarray(self.rows, dtype=np.float64), "steady": self.steady,
                "health": self.health.state()}


def started_from(case, prior):
    """The checkpoint a continued run started from: the case's initial.from_checkpoint, or, on a
    restart (which need not name it), the one the checkpoint resumed from kept."""
    return case.model.initial.from_checkpoint or prior.get("started_from")


class Checkpoints:
    """Checkpoints of a run in out_dir: due every checkpoint.wall_interval seconds of wall time
    and every checkpoint.every_steps steps; at most one per step."""

    def __init__(self, out_dir, case, made_by, prior, wall0, progress):
        self.out_dir, self.case, self.made_by, self.prior = out_dir, case, made_by, prior
        self.cfg = case.model.checkpoint
        self.wall0 = wall0            # when this process's run began (perf_counter)
        self.progress = progress
        self.path = prior.get("path")
        self.saved_step = prior.get("step")
        self.last_wall = time.monotonic()
        self.count = 0
        self.time = 0.0               # seconds spent writing (this rank)

    def due(self, sim):
        return (time.monotonic() - self.last_wall >= self.cfg.wall_interval
                or (self.cfg.every_steps is not None and sim.step_count % self.cfg.every_steps == 0))

    def save(self, sim, extra):
        """Write a checkpoint of `sim` and `extra` (the other handlers' state); returns the
        seconds it took (0 when this step is saved already)."""
        if self.saved_step == sim.step_count:
            return 0.0
        self.saved_step = sim.step_count
        t0 = time.perf_counter()
        sim.sync()
        # the slowest rank's wall time: the state is a file attribute, and parallel HDF5 needs
        # every rank to write the same value (rank-local clocks differ in the last digits)
        wall_so_far = mpi.allmax(sim.comm, time.perf_counter() - self.wall0)
        state = {**sim.state(), **extra, "wall_time_s": self.prior.get("wall_time_s", 0.0) + wall_so_far,
                 "restarts": self.prior.get("restarts", -1) + 1,
                 "started_from": started_from(self.case, self.prior)}
        self.path = checkpoint.write(
            self.out_dir,
            sim.comm,
            sim.p,
            self.case,
            state,
            self.cfg.keep,
            self.made_by,
            checkpoint_fields(sim.integrator),
            pause=float(os.environ.get("MPSPH_CHECKPOINT_PAUSE", 0) or 0),
        )
        took = time.perf_counter() - t0
        self.time += took
        self.count += 1
        self.last_wall = time.monotonic()
        self.progress.note(f"checkpoint {self.path} at step {sim.step_count} ({took:.2f} s)")
        return took
