"""Where the stages and the step's updates run (numerics.backend): on the CPU, each stage's numba
loop (mpsph.scheme) and the loop of mpsph.updates; with "cuda", their CUDA kernels
(mpsph.cuda_stages), which run the same items in one thread per particle, on device copies of
the particle arrays, the neighbour lists and the model's tables.

What issue 16 keeps on the device: the whole state, for the whole run.  The stages, the
integrator's updates, the step's reductions (the dt limits, the skin test, the stability check)
and the halo's copies run there, and only the halo's blocks for other ranks cross to the host
and back, for MPI (a step's field updates not even those where MPI takes device buffers:
devices.gpu_mpi).  In a rebuild the host decides from the positions alone (HOST_FIELDS: the
positions come over, and gid and kind, which never change, are kept there): which rows stay,
go to another rank or arrive, their order in memory, the ghosts; the device moves the rows of
every other field (DeviceRows: kept rows gathered, migrated and ghost blocks placed, periodic
images copied) and builds the neighbour lists (mpsph.cuda_neighbours).  A field crosses back
only when the host reads it: before a measure, an output or a checkpoint (Simulation.sync),
and when the check flags a particle, for the host's diagnosis; the host's arrays of the others
are arrays of their shape that a sync fills.
"""
import numpy as np

from mpsph.decomposition import comm as mpi
from mpsph.decomposition.halo import HostRows

from . import devices, neighbours, updates
from .particles import FIELDS, GHOST_FIELDS, RATES, Image

BACKENDS = ("cpu", "cuda")


class CPU:
    """The host's arrays are the only ones: nothing to copy."""
    name = "cpu"
    wait = None     # nothing runs asynchronously (a timer's wait: mpsph.timers)

    def run(self, st, items, P, L, M, O):
        st.run(items, P, L, M, O)

    def update(self, op, rows, items, U, C):
        """Update `op` (mpsph.updates) at the particles `items` (the solver's `rows`: "fluid" or "owned")."""
        updates.update(op, items, U, C)

    def largest(self, op, rows, items, U, C):
        """The largest value of reduction `op` over `items`; 0 when there are none."""
        updates.update(op, items, U, C)
        return float(np.max(U.out[: items.shape[0]], initial=0.0))

    def rebuilding(self, p):
        """A rebuild (or a rebalance's measure) follows: the host's positions of particles p must
        be current, for its decisions (ownership, order in memory, ghosts)."""

    def neighbours(self, p, grid, radius):
        """The neighbour lists of particles p (mpsph.neighbours.build)."""
        return neighbours.build(p.x, p.gid, p.kind, p.n_own, grid, radius)

    def rebuilt(self, *bundles):
        """The solver replaced its arrays (a rebuild): `bundles` are all of them."""

    def halo_rows(self, p):
        """What makes the halo's copies of rows (decomposition.halo.Halo.update): the particles'
        host arrays."""
        return HostRows(p)

    def to_host(self, everything=False):
        """The host's arrays current: what the device wrote since it last did, copied back (on a
        device: all but the stages' within-support lists, DEVICE_ONLY, unless `everything`)."""


class CUDA:
    """The stages and updates as CUDA kernels on this rank's GPU (its local rank mod the node's GPUs)."""
    name = "cuda"

    def __init__(self, comm):
        from . import cuda_neighbours, cuda_stages
        found, why = devices.cuda_devices()
        if not found:
            raise BackendError(_no_device(why))
        self.cs, self.cn = cuda_stages, cuda_neighbours
        self.comm = comm
        self.gpu, self.gpu_name, _, self.memory = found[devices.device_of(mpi.local_rank(comm), len(found))]
        self.sharing = mpi.sharing(comm, self.gpu)      # the ranks of this node on the same GPU
        cuda_stages.select(self.gpu)
        self.dev = {}           # key -> (the host array, its device copy); keys: _key
        self.newer = set()      # the keys whose device copy was written since the host's
        self.models = {}        # id of a restricted Model the solver holds -> (it, its device copy)
        self.plans = {}         # id of a halo plan's host array -> (it, its device copy), until a rebuild
        # a field update's blocks for other ranks go from device buffers (devices.gpu_mpi)
        self.direct = devices.gpu_mpi()[0] == "device"

    def rebuilding(self, p):
        """The positions alone come to the host, for its decisions; the host wraps them into the
        periodic box, so the device takes them anew from the host (HOST_FIELDS: what the host
        moves itself in a rebuild, DeviceRows).  The rest stays here and moves here.  First the
        memory check, for the rows the rebuild makes on the device before its lists."""
        key = ("P", "x")
        if key in self.newer:
            self.cs.download(self.dev[key][1], p.x)
            self.newer.discard(key)
        self.dev.pop(key, None)
        self.count = p.x.shape[0]
        self._check_memory(_lists_bytes(p, 0))

    def neighbours(self, p, grid, radius):
        """The neighbour lists built on the device (mpsph.cuda_neighbours) from the particles'
        positions and kinds there, which the stages then use; the host's NeighbourList holds
        arrays of their shapes, which a sync fills (the host reads them only for a measure)."""
        start, nbr = self.cn.build(p.x, p.gid, p.kind, self._copy(("P", "x"), p.x), self.cs.to_device(p.gid),
                                   self._copy(("P", "kind"), p.kind), p.n_own, grid, radius,
                                   lambda pairs: self._check_memory(_lists_bytes(p, pairs)))
        nl = neighbours.NeighbourList(np.empty(start.shape, start.dtype), np.empty(nbr.shape, nbr.dtype))
        self.newer = {key for key in self.newer if key[0] != "L"}      # the old lists' marks
        for field, dev in (("start", start), ("nbr", nbr), ("near", self.cs.device_empty(nbr.shape, nbr.dtype)),
                           ("n_near", self.cs.device_zeros(nl.n_near.shape, nl.n_near.dtype))):
            self.dev[("L", field)] = getattr(nl, field), dev
        self.newer.update((("L", "start"), ("L", "nbr")))
        return nl

    def rebuilt(self, *bundles):
        self.count = bundles[0].x.shape[0]
        self._check_memory(sum({id(a): a.nbytes for b in bundles for a in b if hasattr(a, "nbytes")}.values()))
        self.plans.clear()

    def halo_rows(self, p):
        return DeviceRows(self, p)

    def wait(self):
        """Until the kernels launched so far are done (a timer's wait: mpsph.timers)."""
        self.cs.synchronize()

    def to_host(self, everything=False):
        for key in sorted(self.newer - (set() if everything else DEVICE_ONLY)):
            host, dev = self.dev[key]
            self.cs.download(dev, host)
            self.newer.discard(key)

    def run(self, st, items, P, L, M, O):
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
        self.update(op, rows, items, U, C)
        return self.cs.largest(self.dev[("U", "out")][1], items.shape[0])

    def _current(self, tag, bundle):
        """The bundle with device copies of its arrays.  The host writes no array in place between
        rebuilds, and a rebuild replaces them all: a host array that is a new one gets a new copy."""
        return type(bundle)(*(self._copy(_key(tag, field), a) if hasattr(a, "shape") else a
                              for field, a in zip(bundle._fields, bundle)))

    def _copy(self, key, a):
        """The device copy of host array `a` under `key` (a new one for a new host array)."""
        if self.dev.get(key, (None,))[0] is not a:
            self.dev[key] = a, self.cs.to_device(a)
            self.newer.discard(key)
        return self.dev[key][1]

    def _check_memory(self, need):
        """In a rebuild, where every rank comes (it is collective: never where a rank's data decide),
        before its rows are made on the device (rebuilding), before the neighbour lists are
        (their room) and with every array of the step counted (rebuilt): a clear error on every
        rank when `need` bytes of some rank would not fit its GPU's memory (the largest share of
        it is named).  Ranks of a node that take the same GPU must fit it together."""
        ranks, count = [self.comm.Get_rank()], self.count
        if self.sharing is not None and self.sharing.Get_size() > 1:
            ranks = self.sharing.allgather(ranks[0])
            need, count = self.sharing.allreduce(need), self.sharing.allreduce(count)
        worst = mpi.allmax(self.comm, need / self.memory)
        if worst > 1.0:
            gpu, size, has = f"GPU {self.gpu} ({self.gpu_name})", f"{need / 2**30:.3g} GiB", f"{self.memory / 2**30:.3g} GiB"
            if need / self.memory != worst:
                what = f"another rank's particles need {worst:.2f} times its GPU's memory"
            elif len(ranks) == 1:
                what = f"the {count} particles of rank {ranks[0]} (ghosts included) need {size} on {gpu}, which has {has}"
            else:
                what = (f"the {count} particles of ranks {', '.join(map(str, ranks))} (ghosts included), which share "
                        f"{gpu}, need {size} on it, which has {has}")
            raise BackendError(f"numerics.backend = 'cuda': {what}: run on more GPUs (or fewer ranks on each), "
                               "or at a coarser resolution")


class DeviceRows:
    """The halo's copies of rows (decomposition.halo.Halo.update) and a rebuild's moves of them
    (Halo.migrate, plan_ghosts; the solver's order in memory) on a CUDA backend's device copies
    of the particle fields.  A periodic image is copied on the device.  A field update's blocks
    for other ranks are device buffers that MPI sends and receives itself where it can
    (devices.gpu_mpi: a CUDA-aware MPI), else they are staged through the host; a rebuild's
    always cross to the host, whose decisions read their positions, gids and kinds."""

    def __init__(self, backend, p):
        self.be, self.cs, self.p = backend, backend.cs, p

    def _field(self, name):
        dev = self.be._copy(("P", name), getattr(self.p, name))
        return dev.reshape(dev.shape[0], 1) if dev.ndim == 1 else dev

    def _plan(self, a):
        """The device copy of a halo plan's array (rows, shifts), made once per rebuild."""
        if a is None:
            return None
        host, dev = self.be.plans.get(id(a), (None, None))
        if host is not a:
            host, dev = self.be.plans[id(a)] = a, self.cs.to_device(np.ascontiguousarray(a))
        return dev

    def pack(self, idx, names, shift):
        out = np.empty((len(idx), self.p.columns(names)[1]))
        if len(idx):
            buf = self.cs.device_empty(out.shape)
            self._gather(buf, idx, names, shift)
            self.cs.download(buf, out)
        return out

    def send(self, idx, names, shift):
        """A field update's block for another rank: on the device when MPI takes device buffers."""
        if not self.be.direct or not len(idx):
            return self.pack(idx, names, shift)
        buf = self.cs.device_empty((len(idx), self.p.columns(names)[1]))
        self._gather(buf, idx, names, shift)
        self.cs.synchronize()
        return buf

    def empty(self, shape, dtype):
        """A receive buffer of a field update's block (see send)."""
        return self.cs.device_empty(shape, dtype) if self.be.direct else np.empty(shape, dtype)

    def _gather(self, buf, idx, names, shift):
        """Rows idx of the named fields into the device block buf (positions shifted)."""
        for name, c, w in self.p.columns(names)[0]:
            self.cs.copy_rows(len(idx), buf, 0, c, self._field(name), 0, w, self._plan(idx),
                              self._plan(shift) if name == "x" else None)

    def image(self, start, idx, names, shift):
        for name in names:
            a = self._field(name)
            self.cs.copy_rows(len(idx), a, start, 0, a, 0, a.shape[1], self._plan(idx),
                              self._plan(shift) if name == "x" else None)
        self.be.newer.update(("P", f) for f in names)

    def place(self, start, block, names):
        blk = block if self.be.direct else self.cs.to_device(np.ascontiguousarray(block))   # see empty
        for name, c, w in self.p.columns(names)[0]:
            self.cs.copy_rows(len(block), self._field(name), start, 0, blk, c, w)
        self.be.newer.update(("P", f) for f in names)

    # -- a rebuild's moves: the host moves HOST_FIELDS on its own arrays, the device the rest --
    def assemble(self, keep, incoming, ghosts):
        """The new layout of Particles.set_owned_and_ghosts: kept rows gathered on the device,
        migrated blocks (all fields) and other ranks' ghost blocks placed from the host, this
        rank's periodic images (Image) copied on the device, the rates' ghost rows zero."""
        p = self.p
        old = {f: self._field(f) for f in DEVICE_FIELDS}
        n_keep = len(range(p.n_own)[keep]) if isinstance(keep, slice) else len(keep)
        keep_dev = None if isinstance(keep, slice) else self._plan(keep)
        p.set_owned_and_ghosts(keep, incoming, ghosts, fields=HOST_FIELDS)
        blocks = [(self.cs.to_device(np.ascontiguousarray(b)), p.columns(FIELDS)[0]) for b in incoming if len(b)]
        blocks += [b if isinstance(b, Image) else (self.cs.to_device(np.ascontiguousarray(b)),
                                                   p.columns(GHOST_FIELDS)[0]) for b in ghosts if len(b)]
        for f in DEVICE_FIELDS:
            src = old[f]
            new = self.cs.device_zeros((p.n, src.shape[1]), src.dtype)
            self.cs.copy_rows(n_keep, new, 0, 0, src, 0, src.shape[1], keep_dev)
            start = n_keep
            for b in blocks:
                if isinstance(b, Image):
                    if f in GHOST_FIELDS:
                        self.cs.copy_rows(len(b), new, start, 0, src, 0, src.shape[1], self._plan(b.idx))
                    start += len(b)
                    continue
                blk, cols = b
                for name, c, w in cols:
                    if name == f:
                        self.cs.copy_rows(blk.shape[0], new, start, 0, blk, c, w)
                start += blk.shape[0]
            self._replace(f, new)

    def reorder(self, idx):
        """The owned particles idx, in that order, and no ghosts (Particles.keep_owned)."""
        p = self.p
        rows = self._plan(np.ascontiguousarray(idx))
        old = {f: self._field(f) for f in DEVICE_FIELDS}
        p.keep_owned(idx, fields=HOST_FIELDS)
        for f in DEVICE_FIELDS:
            new = self.cs.device_empty((p.n, old[f].shape[1]), old[f].dtype)
            self.cs.copy_rows(p.n, new, 0, 0, old[f], 0, new.shape[1], rows)
            self._replace(f, new)

    def reference(self):
        """xr = x on the device, from the host's positions (the truth in a rebuild)."""
        x = self._field("x")
        self.cs.copy_rows(x.shape[0], self._field("xr"), 0, 0, x, 0, x.shape[1])
        self.be.newer.add(("P", "xr"))

    def _replace(self, f, new):
        """Field f's device array replaced by `new` (n x columns); the host's becomes an array of
        its shape, filled at a sync."""
        shape = (self.p.n, self.p.dim) if FIELDS[f][1] else (self.p.n,)
        host = np.empty(shape, FIELDS[f][0])
        setattr(self.p, f, host)
        self.be.dev[("P", f)] = host, new.reshape(shape)
        self.be.newer.add(("P", f))


# the number density's within-support lists, which the stages alone read: as long as the pair list,
# rewritten at every evaluation, and no host code reads them (the host's measures read start and
# nbr), so a sync leaves them on the device
DEVICE_ONLY = frozenset({("L", "near"), ("L", "n_near")})

# what the host moves itself in a rebuild (its decisions read them); the device moves the rest
HOST_FIELDS = ("x", "gid", "kind")
DEVICE_FIELDS = tuple(f for f in FIELDS if f not in HOST_FIELDS)


def _lists_bytes(p, pairs):
    """The device bytes of particles p's fields and of neighbour lists of `pairs` entries."""
    return (sum(getattr(p, f).nbytes for f in FIELDS) + (p.n_own + 1) * 8 + p.n_own * 8
            + 2 * pairs * np.dtype(neighbours.NBR).itemsize)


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
    if not found:
        return _no_device(why)
    try:
        devices.gpu_mpi()
    except ValueError as exc:
        return f"numerics.backend = 'cuda': {exc}"
    return None


def _no_device(why):
    return f"numerics.backend = 'cuda': {why}; use backend 'cpu'"


def make(name, comm):
    """The backend `name` (BACKENDS) for this rank."""
    return CUDA(comm) if name == "cuda" else CPU()
