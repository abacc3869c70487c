"""Where the stages and the step's updates run (numerics.backend): on the CPU, each stage's numba
loop (mpsph.scheme) and the loop of mpsph.updates; with "cuda", their CUDA kernels
(mpsph.cuda_stages), which run the same items in one thread per particle, on device copies of
the particle arrays, the neighbour lists and the model's tables.

What this step of issue 16 keeps on the device: the whole state between rebuilds.  The stages,
the integrator's updates and the step's reductions (the dt limits, the skin test, the stability
check) run there; a device copy is sent again only where the host wrote (the ghosts after a
halo update, everything after a rebuild), and a field crosses back only when the host reads it:
the fields of a halo update before it (the halo's copies still run on the host), everything
before a rebuild, a measure, an output or a checkpoint (Simulation.sync), and everything when
the check flags a particle, for the host's diagnosis.
"""
import numpy as np

from mpsph.decomposition import comm as mpi

from . import devices, updates
from .particles import FIELDS, RATES

BACKENDS = ("cpu", "cuda")


class CPU:
    """The host's arrays are the only ones: nothing to copy."""
    name = "cpu"

    def run(self, st, items, P, L, M, O):
        st.run(items, P, L, M, O)

    def update(self, op, rows, items, U, C):
        """Update `op` (mpsph.updates) at the particles `items` (the solver's `rows`: "fluid" or "owned")."""
        updates.update(op, items, U, C)

    def largest(self, op, rows, items, U, C):
        """The largest value of reduction `op` over `items`; 0 when there are none."""
        updates.update(op, items, U, C)
        return float(np.max(U.out[: items.shape[0]], initial=0.0))

    def rebuilt(self, *bundles):
        """The solver replaced its arrays (a rebuild): `bundles` are all of them."""

    def changed(self, fields):
        """The host wrote these particle fields (names of mpsph.particles.FIELDS) in place."""

    def to_host(self, fields=None):
        """The host's copies of `fields` (particle fields; None: every array) current."""


class CUDA:
    """The stages and updates as CUDA kernels on this rank's GPU (its local rank mod the node's GPUs)."""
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
        self.dev = {}           # key -> (the host array, its device copy); keys: _key
        self.stale = set()      # the keys whose host array was written since it was copied
        self.newer = set()      # the keys whose device copy was written since the host's
        self.models = {}        # id of a restricted Model the solver holds -> (it, its device copy)
        self.need = None        # bytes of the arrays of the last rebuild, until checked

    def rebuilt(self, *bundles):
        self.need = sum({id(a): a.nbytes for b in bundles for a in b if hasattr(a, "nbytes")}.values())
        self.count = bundles[0].x.shape[0]
        self.stale.update(("P", f) for f in FIELDS)   # a field kept in place was rewritten too

    def changed(self, fields):
        assert not self.newer.intersection(("P", f) for f in fields), "host wrote a field the device holds newer"
        self.stale.update(("P", f) for f in fields)

    def to_host(self, fields=None):
        keys = self.newer if fields is None else self.newer.intersection(("P", f) for f in fields)
        for key in sorted(keys):
            host, dev = self.dev[key]
            self.cs.download(dev, host)
        self.newer -= keys

    def run(self, st, items, P, L, M, O):
        if self.cs.item_of(st.run) is None:
            self.to_host()                  # a host step between stages (the curvature passes' copy)
            st.run(items, P, L, M, O)
            self.changed(st.writes)
            return
        if id(M) not in self.models:
            self.models[id(M)] = (M, self.cs.device_bundle(M))
        dev = [self._current(tag, b) for tag, b in (("P", P), ("L", L), ("O", O))]
        self.cs.launch(st.run, self._copy(("items", st.items), items), dev[0], dev[1], self.models[id(M)][1], dev[2])
        self.newer.update(("P", f) for f in st.writes)
        self.newer.update(("L", f) for f in ("near", "n_near"))     # the number density's within-support lists
        self.newer.update(_key("O", f) for f in O._fields)

    def update(self, op, rows, items, U, C):
        self.cs.update(op, self._copy(("items", rows), items), self._current("U", U), C)
        self.newer.update(_key("U", f) for f in updates.WRITES.get(op, ()))

    def largest(self, op, rows, items, U, C):
        dev = self._current("U", U)
        self.cs.update(op, self._copy(("items", rows), items), dev, C)
        return self.cs.largest(dev.out, items.shape[0])

    def _current(self, tag, bundle):
        """The bundle with device copies of its arrays, made current where the host changed: a
        host array that is a new one (a rebuild replaces them all) gets a new copy."""
        if self.need is not None:
            self._check_memory()
        return type(bundle)(*(self._copy(_key(tag, field), a) if hasattr(a, "shape") else a
                              for field, a in zip(bundle._fields, bundle)))

    def _copy(self, key, a):
        """The device copy of host array `a` under `key`, current."""
        host, dev = self.dev.get(key, (None, None))
        if host is not a:
            self.dev[key] = a, self.cs.to_device(a)
            self.newer.discard(key)
        elif key in self.stale:
            self.cs.upload(dev, a)
        self.stale.discard(key)
        return self.dev[key][1]

    def _check_memory(self):
        """After a rebuild, before its arrays are copied: a clear error on every rank when those of
        some rank would not fit its GPU's memory (the largest share of it is named)."""
        need, self.need = self.need, None
        worst = mpi.allmax(self.comm, need / self.memory)
        if worst > 1.0:
            mine = need / self.memory == worst
            raise BackendError(
                "numerics.backend = 'cuda': " + (
                    f"the {self.count} particles of rank {self.comm.Get_rank()} (ghosts included) need "
                    f"{need / 2**30:.3g} GiB on GPU {self.gpu} ({self.gpu_name}), which has {self.memory / 2**30:.3g} GiB"
                    if mine else f"another rank's particles need {worst:.2f} times its GPU's memory")
                + ": run on more ranks or GPUs, or at a coarser resolution")


def _key(tag, field):
    """Where a bundle's array is kept on the device: a particle field under ("P", name), whichever
    bundle holds it (the stages' rates are the particles' own); else under its bundle's tag."""
    shared = tag == "P" or (tag == "O" and field in RATES) or (tag == "U" and field in FIELDS)
    return ("P", field) if shared else (tag, field)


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
