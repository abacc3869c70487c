"""A whole run: the time loop with stop criteria, diagnostics checks, progress and summary.json."""
import math
import os
import sys
import time

import numpy as np

from . import diagnostics
from .solver import Simulation
from mpsph.decomposition import comm as mpi
from mpsph.io import summary as summary_io


class Progress:
    """A tqdm bar on a terminal, plain lines every `log_every` steps in a log."""

    def __init__(self, enabled, log_every, total_time, max_steps, stream=sys.stderr):
        self.enabled = enabled
        self.log_every = log_every
        self.total_time = total_time
        self.max_steps = max_steps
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
            eta = el * (1 - fr) / fr if fr > 0 else math.nan
            print(f"step {step:8d}  t {t:10.5g}  dt {dt:9.3g}  {extra}  ETA {_hms(eta)}",
                  file=self.stream, flush=True)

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


def monitor_value(sim, diag):
    if diag is not None:
        return diag["nu_mean"]
    return diagnostics.kinetic_energy(sim)


def run(case, out_dir=None, progress=True, sim=None):
    """Run a case to its stop criterion; write summary.json into out_dir (if given) and return it."""
    rc = case.model.run
    sim = sim or Simulation(case)
    root = sim.rank == 0
    cavity = diagnostics.is_cavity(case)
    prog = Progress(progress and root, rc.log_every, rc.end_time, rc.max_steps)
    history = []
    diag = None
    steady = False
    wall0 = time.perf_counter()
    fluid_steps = 0
    extra = ""
    try:
        while True:
            if rc.max_steps is not None and sim.step_count >= rc.max_steps:
                break
            if rc.end_time is not None and sim.t >= rc.end_time * (1 - 1e-12):
                break
            dt_max = (rc.end_time - sim.t) if rc.end_time is not None else math.inf
            sim.step(dt_max)
            fluid_steps += sim.fluid.size
            if sim.step_count % rc.check_every == 0:
                diag = diagnostics.cavity(sim) if cavity else None
                mon = monitor_value(sim, diag)
                history.append((sim.step_count, sim.t, mon))
                extra = f"Nu {mon:.4f}" if cavity else f"KE {mon:.4g}"
                if rc.steady_tol > 0 and is_steady([hv[2] for hv in history], rc.steady_window, rc.steady_tol):
                    steady = True
                    break
            prog.update(sim.step_count, sim.t, sim.dt, extra)
    finally:
        prog.close()
    wall = mpi.allmax(sim.comm, time.perf_counter() - wall0)
    fluid_steps = mpi.allsum(sim.comm, fluid_steps)
    if cavity:
        diag = diagnostics.cavity(sim)
    summary = {
        "case": case.name,
        "source": case.source,
        "overrides": case.overrides,
        "ranks": sim.nranks,
        "threads": _threads(),
        "particles": int(mpi.allsum(sim.comm, sim.p.n_own)),
        "fluid_particles": int(mpi.allsum(sim.comm, sim.fluid.size)),
        "imbalance": sim.last_imbalance,
        "steps": int(sim.step_count),
        "t_end": sim.t,
        "dt_last": sim.dt,
        "wall_time_s": wall,
        "particle_steps_per_s": fluid_steps / wall if wall > 0 else None,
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
        "monitor_history": [list(hv) for hv in history],
    }
    if out_dir is not None and root:
        summary_io.write(os.path.join(out_dir, "summary.json"), summary)
    return summary


def _threads():
    import numba
    return int(numba.get_num_threads())
