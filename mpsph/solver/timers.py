"""Wall time per part of the step on this rank: each stage of an evaluation by its name
(mpsph.solver.stages), and the neighbour rebuild ("neighbours": migration, ghosts, lists), the ghosts'
field updates ("halo"), the integrator's updates ("updates"), the step's reductions (the dt
limits, the skin test, the stability check: "reductions"), the field output and the
checkpoints.  The calls are counted
too: a part a scene does not need never appears (tests/test_timers.py).  On a GPU the kernels run
while the host goes on, so a part's time is that of its launches unless the run profiles
(run.profile, `mpsph run --profile`): then the timer waits for the device before it reads the
clock, so that a part's kernels count in it, at the cost of a wait after every part."""
import time


class Timers:
    def __init__(self, wait=None):
        self.seconds = {}
        self.calls = {}
        self.wait = wait  # the backend's wait for its device (None: the CPU, or a run that does not profile)

    @classmethod
    def of(cls, case, backend):
        """The timers of a run of `case` on `backend`: waiting for the device only when profiling."""
        return cls(backend.wait if case.model.run.profile else None)

    def start(self):
        return time.perf_counter()

    def stop(self, name, t0):
        """Add the time since t0 (start) to part `name`."""
        if self.wait is not None:
            self.wait()
        self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
        self.calls[name] = self.calls.get(name, 0) + 1

    def add(self, name, seconds, calls):
        """Time measured elsewhere (the output's writers)."""
        if calls:
            self.seconds[name] = self.seconds.get(name, 0.0) + seconds
            self.calls[name] = self.calls.get(name, 0) + calls


def table(comm, timers, wall):
    """summary.json's "parts": each part's calls and seconds (the largest over the ranks) and its
    share of the run's wall time, the costliest first."""
    from mpsph.decomposition import comm as mpi
    names = set(timers.seconds)
    if comm.Get_size() > 1:
        names = set().union(*comm.allgather(names))
    out = {}
    for name in sorted(names):
        s = mpi.allmax(comm, timers.seconds.get(name, 0.0))
        out[name] = {"calls": int(mpi.allmax(comm, timers.calls.get(name, 0))), "seconds": s,
                     "share": s / wall if wall > 0 else None}
    return dict(sorted(out.items(), key=lambda kv: -kv[1]["seconds"]))
