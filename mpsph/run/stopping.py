"""Requests to stop a run early and cleanly, with a checkpoint: SIGTERM or SIGUSR1 (what SLURM
sends with --signal, and what mpirun forwards), a file named STOP in the output folder, or the
wall-clock limit of --max-walltime drawing near.  Every rank must stop at the same step, so the
requests are combined over ranks at every step (one small max reduction)."""
import math
import os
import signal
import time

import numpy as np

from mpsph.decomposition import comm as mpi

SIGNALS = {signal.SIGTERM: "SIGTERM", signal.SIGUSR1: "SIGUSR1"}
REASONS = ("SIGTERM", "SIGUSR1", "STOP file", "max-walltime")
# how often rank 0 looks for the STOP file (a stat on a parallel file system is not free)
STOP_FILE_POLL_S = 1.0
# kept in hand below --max-walltime: so many of the longest steps seen, checkpoint writes, and seconds
STEP_RESERVE, CHECKPOINT_RESERVE, FIXED_RESERVE_S = 3.0, 2.0, 2.0


def parse_walltime(text):
    """Seconds from 'SECONDS', 'MM:SS', 'HH:MM:SS' or 'D-HH:MM:SS' (SLURM's forms)."""
    t = str(text).strip()
    days = 0
    if "-" in t:
        d, t = t.split("-", 1)
        days = int(d)
    parts = [float(x) for x in t.split(":")]
    if not 1 <= len(parts) <= 3 or any(x < 0 for x in parts):
        raise ValueError(text)
    secs = 0.0
    for x in parts:
        secs = secs * 60 + x
    secs += 86400 * days
    if not (secs > 0 and math.isfinite(secs)):
        raise ValueError(text)
    return secs


def slurm_time_left():
    """Seconds left to this SLURM job (squeue's %L), or None when it has no limit; raises
    ValueError outside a job or when squeue cannot say."""
    import subprocess
    job = os.environ.get("SLURM_JOB_ID")
    if not job:
        raise ValueError("not inside a SLURM job (SLURM_JOB_ID is not set)")
    try:
        left = subprocess.run(["squeue", "-h", "-j", job, "-o", "%L"], capture_output=True, text=True,
                              timeout=60, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError) as exc:
        raise ValueError(f"squeue could not tell the time left to job {job} ({exc})") from None
    if left in ("UNLIMITED", "NOT_SET", "INVALID"):
        return None
    try:
        return parse_walltime(left)
    except ValueError:
        raise ValueError(f"squeue gave {left!r} as the time left to job {job}") from None


class StopRequests:
    def __init__(self, comm, out_dir, max_walltime=None, started=None):
        self.comm = comm
        self.root = comm.Get_rank() == 0
        self.stop_file = os.path.join(out_dir, "STOP") if out_dir else None
        self.limit = max_walltime
        self.started = started if started is not None else time.monotonic()
        self.signalled = 0.0             # index + 1 into REASONS of a signal received
        self.longest_step = 0.0
        self.checkpoint_time = 0.0       # the longest checkpoint write seen
        self._last_poll = -math.inf
        self._file_seen = False
        self._old = {}

    def install(self):
        for sig, name in SIGNALS.items():
            self._old[sig] = signal.signal(sig, self._handler)
        return self

    def uninstall(self):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}

    def _handler(self, signum, _frame):
        self.signalled = float(REASONS.index(SIGNALS[signum]) + 1)

    def clear_stop_file(self):
        """A STOP file left from an earlier stop would end the resumed run at once."""
        if self.root and self.stop_file and os.path.exists(self.stop_file):
            os.remove(self.stop_file)

    def elapsed(self):
        return time.monotonic() - self.started

    def reserve(self):
        return STEP_RESERVE * self.longest_step + CHECKPOINT_RESERVE * self.checkpoint_time + FIXED_RESERVE_S

    def check(self, step_seconds, checkpoint_due=False):
        """(The reason to stop now or None, whether a checkpoint is due), the same on every rank:
        `checkpoint_due` is this rank's view (a wall-clock interval), true when any rank's is."""
        self.longest_step = max(self.longest_step, step_seconds)
        found = self.signalled
        if self.root and self.stop_file:
            now = time.monotonic()
            if now - self._last_poll >= STOP_FILE_POLL_S:
                self._last_poll = now
                self._file_seen = os.path.exists(self.stop_file)
            if self._file_seen:
                found = max(found, 3.0)
        if self.limit is not None and self.elapsed() + self.reserve() >= self.limit:
            found = max(found, 4.0)
        found, due = (float(q) for q in mpi.allmax(self.comm, np.array([found, float(checkpoint_due)])))
        return (REASONS[int(found) - 1] if found else None), bool(due)
