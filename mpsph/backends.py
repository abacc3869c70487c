"""Where the stages run (numerics.backend): on the CPU, each stage's numba loop (mpsph.scheme);
with "cuda", each stage's CUDA kernel (mpsph.cuda_stages), which runs the same item in one
thread per particle, on device copies of the particle arrays, the neighbour lists and the
model's tables.

What this step of issue 16 keeps on the device and what it does not: the stages' inputs stay
there between stages and between evaluations, and only what the host changed crosses to the
device (the state after the integrator wrote it, the ghosts after a halo update, everything
after a rebuild); what a stage writes crosses back after it, for the halo, the integrator, the
dt limits and the checks, which still run on the host.  So a step moves the state and the
rates across once per evaluation, and a rebuild moves everything.
"""
from mpsph.decomposition import comm as mpi

from . import devices
from .particles import RATES

BACKENDS = ("cpu", "cuda")


class CPU:
    name = "cpu"

    def run(self, st, items, P, L, M, O):
        st.run(items, P, L, M, O)

    def changed(self, fields):
        """The host wrote these particle fields (names of mpsph.particles.FIELDS) in place."""


class CUDA:
    """The stages as CUDA kernels on this rank's GPU (its local rank mod the node's GPUs)."""
    name = "cuda"

    def __init__(self, comm):
        from . import cuda_stages
        found, why = devices.cuda_devices()
        if not found:
            raise BackendError(_no_device(why))
        self.cs = cuda_stages
        self.comm = comm
        self.gpu, self.gpu_name, _, self.memory = found[devices.device_of(mpi.local_rank(comm), len(found))]
        cuda_stages.select(self.gpu)
        self.dev = {}           # (bundle, field) -> (the host array, its device copy)
        self.stale = set()      # the keys whose host array was written since it was copied
        self.models = {}        # id of a restricted Model the solver holds -> (it, its device copy)

    def changed(self, fields):
        self.stale.update(("P", f) for f in fields)
        self.stale.update(("O", f) for f in fields if f in RATES)

    def run(self, st, items, P, L, M, O):
        if self.cs.item_of(st.run) is None:
            st.run(items, P, L, M, O)       # a host step between stages (the curvature passes' copy)
            self.changed(st.writes)
            return
        if self.dev.get(("P", "x"), (None,))[0] is not P.x:     # the first stage after a rebuild
            self._check_memory(P, L, O)
        if id(M) not in self.models:
            self.models[id(M)] = (M, self.cs.device_bundle(M))
        dev = [self._current(tag, b) for tag, b in (("P", P), ("L", L), ("O", O))]
        rows = self._copy(("items", st.items), items)
        self.cs.launch(st.run, rows, dev[0], dev[1], self.models[id(M)][1], dev[2])
        # back to the host: what the stage may write (its declared fields, the number density's
        # near lists, the outputs), for the halo, the integrator and the checks
        for tag, bundle, fields in (("P", P, st.writes), ("L", L, ("near", "n_near")), ("O", O, O._fields)):
            for f in fields:
                self.cs.download(self.dev[(tag, f)][1], getattr(bundle, f))

    def _current(self, tag, bundle):
        """The bundle with device copies of its arrays, made current where the host changed: a
        host array that is a new one (a rebuild replaces them all) gets a new copy."""
        return type(bundle)(*(self._copy((tag, field), a) if hasattr(a, "shape") else a
                              for field, a in zip(bundle._fields, bundle)))

    def _copy(self, key, a):
        """The device copy of host array `a` under `key`, current."""
        host, dev = self.dev.get(key, (None, None))
        if host is not a:
            self.dev[key] = a, self.cs.to_device(a)
        elif key in self.stale:
            self.cs.upload(dev, a)
        self.stale.discard(key)
        return self.dev[key][1]

    def _check_memory(self, P, L, O):
        """After a rebuild, before its arrays are copied: a clear error on every rank when those of
        some rank would not fit its GPU's memory (the largest share of it is named)."""
        need = sum(a.nbytes for b in (P, L, O) for a in b if hasattr(a, "nbytes"))
        worst = mpi.allmax(self.comm, need / self.memory)
        if worst > 1.0:
            mine = need / self.memory == worst
            raise BackendError(
                "numerics.backend = 'cuda': " + (
                    f"the {P.x.shape[0]} particles of rank {self.comm.Get_rank()} (ghosts included) need "
                    f"{need / 2**30:.3g} GiB on GPU {self.gpu} ({self.gpu_name}), which has {self.memory / 2**30:.3g} GiB"
                    if mine else f"another rank's particles need {worst:.2f} times its GPU's memory")
                + ": run on more ranks or GPUs, or at a coarser resolution")


class BackendError(RuntimeError):
    pass


def unavailable(name):
    """Why backend `name` cannot run here (a one-line error), or None when it can."""
    if name != "cuda":
        return None
    found, why = devices.cuda_devices()
    return None if found else _no_device(why)


def _no_device(why):
    return f"numerics.backend = 'cuda': {why}; use backend 'cpu'"


def make(name, comm):
    """The backend `name` (BACKENDS) for this rank."""
    return CUDA(comm) if name == "cuda" else CPU()
