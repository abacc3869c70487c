"""The CUDA backend (numerics.backend = "cuda"): the stages' and updates' kernels (mpsph.gpu.stages),
which run the CPU's very items in one thread per particle, on device copies of the particle
arrays, the neighbour lists and the model's tables.

What stays on the device: the whole state, for the whole run.  The stages, the
integrator's updates, the step's reductions (the dt limits, the skin test, the stability check),
the halo's copies and a rebuild run there: its decisions (the wrap, the owners, the ghosts'
selections, the order in memory: DeviceRows, by the host's own items) and its moves of every
field's rows, and the neighbour build (mpsph.gpu.neighbours).  Only the blocks for other ranks
cross to the host and back, for MPI (a step's field updates not even those where MPI takes
device buffers: devices.gpu_mpi), and the counts that size arrays.  The host's arrays are arrays
of their shape that a sync fills: a field crosses back only when the host reads it, before a
measure, an output or a checkpoint (Simulation.sync), for a rebalance's measure (fetch), and
when the check flags a particle, for the host's diagnosis.  The arrays the host makes for the
device (zeros, the item lists) are made there too (mpsph.gpu.copies.DeviceCopies.made_for), not
copied.
"""
import numpy as np

from mpsph.core import neighbours
from mpsph.core.particles import FIELDS, GHOST_FIELDS, Image, map_of
from mpsph.decomposition import comm as mpi
from mpsph.gpu import devices
from mpsph.gpu.copies import DeviceCopies, Key, key_of
from mpsph.sph import updates


class BackendError(RuntimeError):
    """A backend that cannot run the case here (no device, or the particles do not fit)."""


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


class CUDA:
    """The stages and updates as CUDA kernels on this rank's GPU (its local rank mod the node's GPUs)."""
    name = "cuda"

    def __init__(self, comm, fma=False):
        from mpsph.gpu import neighbours as cuda_neighbours
        from mpsph.gpu import rebuild as cuda_rebuild
        from mpsph.gpu import stages as cuda_stages
        found, why = devices.cuda_devices()
        if not found:
            raise BackendError(_no_device(why))
        cuda_stages.contraction(fma)
        self.cs, self.cn, self.cr = cuda_stages, cuda_neighbours, cuda_rebuild
        self.comm = comm
        self.gpu, self.gpu_name, _, self.memory = found[devices.device_of(mpi.local_rank(comm), len(found))]
        self.sharing = mpi.sharing(comm, self.gpu)      # the ranks of this node on the same GPU
        cuda_stages.select(self.gpu)
        self.copies = DeviceCopies(cuda_stages)     # the device copies of the host's arrays
        # a field update's blocks for other ranks go from device buffers (devices.gpu_mpi)
        self.direct = devices.gpu_mpi()[0] == "device"
        self.reductions = cuda_stages.Largest()      # a step's reductions, read back together

    def rebuilding(self, p):
        """The old neighbour lists freed (DeviceCopies.rebuilding), and the memory check, for the
        rows the rebuild makes on the device before its lists."""
        self.copies.rebuilding()
        self.count = p.x.shape[0]
        self._check_memory(_lists_bytes(p, 0))

    def fetch(self, p, names):
        self.copies.download(Key("P", f) for f in names)

    def zeros(self, shape, dtype=np.float64):
        """A host array of zeros, whose device copy is made on the device."""
        host = np.zeros(shape, dtype)
        self.copies.made_for(host, self.cs.device_zeros(shape, dtype))
        return host

    def arange(self, n):
        """0..n-1 on the host, and made on the device for it."""
        host = np.arange(n)
        self.copies.made_for(host, self.cr.arange(n))
        return host

    def neighbours(self, p, grid, radius):
        """The neighbour lists built on the device (mpsph.gpu.neighbours) from the particles'
        positions and kinds there, which the stages then use; the host's NeighbourList holds
        arrays of their shapes, which a sync fills (the host reads them only for a measure)."""
        start, nbr = self.cn.build(
            p.n_own,
            *(self.copies.of(Key("P", f), getattr(p, f)) for f in ("x", "gid", "kind")),
            grid,
            radius,
            lambda pairs: self._check_memory(_lists_bytes(p, pairs)),
        )
        nl = neighbours.NeighbourList(np.empty(start.shape, start.dtype), np.empty(nbr.shape, nbr.dtype))
        for field, dev in (
            ("start", start),
            ("nbr", nbr),
            ("near", self.cs.device_empty(nbr.shape, nbr.dtype)),
            ("n_near", self.cs.device_zeros(nl.n_near.shape, nl.n_near.dtype)),
        ):
            self.copies.put(Key("L", field), getattr(nl, field), dev, newer=field in ("start", "nbr"))
        return nl

    def rebuilt(self, *bundles):
        self.count = bundles[0].x.shape[0]
        self._check_memory(
            sum({id(a): a.nbytes for b in bundles for a in b if hasattr(a, "nbytes")}.values())
        )

    def halo_rows(self, p):
        return DeviceRows(self, p)

    def wait(self):
        """Until the kernels launched so far are done (a timer's wait: mpsph.solver.timers)."""
        self.cs.synchronize()

    def to_host(self, everything=False):
        self.copies.to_host(everything)

    def run(self, st, items, P, L, M, O):
        c = self.copies
        self.cs.launch(st.run, c.of(Key("items", st.items), items), c.bundle("P", P), c.bundle("L", L),
                       c.model(M), c.bundle("O", O))
        c.wrote(Key("P", f) for f in st.writes)
        c.wrote(Key("L", f) for f in ("near", "n_near"))  # the number density's within-support lists
        c.wrote(key_of("O", f) for f in O._fields)

    def update(self, op, rows, items, U, C):
        c = self.copies
        self.cs.update(op, c.of(Key("items", rows), items), c.bundle("U", U), C)
        c.wrote(key_of("U", f) for f in updates.WRITES.get(op, ()))

    def largest(self, reductions):
        """Each reduction into a slot on the device, the slots read back together."""
        c = self.copies
        for op, rows, items, U, C in reductions:
            self.reductions.take(op, c.of(Key("items", rows), items), c.bundle("U", U), C)
        return self.reductions.read()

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
            gpu, size, has = (
                f"GPU {self.gpu} ({self.gpu_name})",
                f"{need / 2**30:.3g} GiB",
                f"{self.memory / 2**30:.3g} GiB",
            )
            if need / self.memory != worst:
                what = f"another rank's particles need {worst:.2f} times its GPU's memory"
            elif len(ranks) == 1:
                what = (f"the {count} particles of rank {ranks[0]} (ghosts included) need {size} on {gpu}, "
                        f"which has {has}")
            else:
                what = (f"the {count} particles of ranks {', '.join(map(str, ranks))} (ghosts included), "
                        f"which share {gpu}, need {size} on it, which has {has}")
            raise BackendError(f"numerics.backend = 'cuda': {what}: run on more GPUs (or fewer ranks on "
                               "each), or at a coarser resolution")


class DeviceRows:
    """The halo's copies of rows (decomposition.halo.Halo.update), and a rebuild's decisions and
    moves of them (Halo.migrate, plan_ghosts; the solver's order in memory and item lists), on a
    CUDA backend's device copies of the particle fields: the twin of decomposition.halo.HostRows,
    deciding by the same items (decomposition.decide, through mpsph.gpu.rebuild).  The plan's
    rows and shifts are device arrays.  The blocks for other ranks (a field update's, a rebuild's
    migrating particles and new ghosts) are device buffers that MPI sends and receives itself
    where it can (devices.gpu_mpi: a CUDA-aware MPI), else they are staged through the host;
    nothing else of the particles crosses."""

    def __init__(self, backend, p):
        self.be, self.cs, self.cr, self.p = backend, backend.cs, backend.cr, p
        self.copies = backend.copies
        self.taken = {}         # the scratch buffers this update (or rebuild) took, by use and shape

    def _field(self, name):
        dev = self._flat(name)
        return dev.reshape(dev.shape[0], 1) if dev.ndim == 1 else dev

    def _flat(self, name):
        return self.copies.of(Key("P", name), getattr(self.p, name))

    def _const(self, a):
        return self.copies.constant(a)

    def wrap(self, lo, size, periodic):
        self.cr.wrap(
            self._field("x"), self.p.n_own, self._const(lo), self._const(size), self._const(periodic)
        )
        self.copies.wrote([Key("P", "x")])

    def owners(self, grid, owner):
        n = self.p.n_own
        dest, bad = self.cr.owners(self._field("x"), n, self._const(grid.origin), grid.cell,
                                   self._const(grid.dims), self._const(owner))
        if bad < n:
            self.be.cn.outside(grid, self._field("x"), self._flat("gid"), bad)
        return dest

    def where(self, dest, r):
        return self.cr.where(dest, dest.shape[0], r)

    def inside(self, boxes):
        return self.cr.inside(self._field("x"), self.p.n_own,
                              [tuple(self._const(a) for a in box) for box in boxes])

    def join(self, parts):
        return self.cr.join(parts)

    def repeat(self, parts, d):
        return self.cr.repeat([(k, self._const(s)) for k, s in parts], d)

    def spatial_order(self, grid):
        n = self.p.n_own
        order, bad = self.cr.spatial_order(self._field("x"), self._flat("gid"), self._flat("kind"), n, grid)
        if bad < n:
            self.be.cn.outside(grid, self._field("x"), self._flat("gid"), bad)
        return order

    def kinds(self):
        """HostRows.kinds, with device twins: the host's index arrays are made from the fluid's
        count alone when the fluid is one leading block (the solver's order), else copied over."""
        n = self.p.n_own
        fluid, other = self.cr.kinds(self._flat("kind"), n)
        nf = fluid.shape[0]
        if nf == n or nf == 0 or int(self.be.cn.scalar(other, 0)) == nf:
            host = np.arange(nf), np.arange(nf, n)
            fsel = slice(0, nf)
        else:
            host = tuple(np.empty(a.shape, np.int64) for a in (fluid, other))
            for a, h in zip((fluid, other), host):
                self.cs.download(a, h)
            fsel = host[0]
        for h, a in zip(host, (fluid, other)):
            self.copies.made_for(h, a)
        return host[0], fsel, host[1]

    # -- a rebuild's moves and the field updates' copies --
    def send(self, idx, names, shift, sign):
        """Rows idx of the named fields as a block for another rank (under the rows' maps): a
        device buffer where MPI takes them, else a host copy."""
        buf = self._scratch("send", (len(idx), self.p.columns(names)[1]), np.float64, True)
        if len(idx):
            self._gather(buf, idx, names, shift, sign)
        if self.be.direct:
            self.cs.synchronize()
            return buf
        out = self._scratch("send", buf.shape, np.float64, False)
        if len(idx):
            self.cs.download(buf, out)
        return out

    def _scratch(self, use, shape, dtype, device):
        """A buffer of a halo's exchange, made once per rebuild (the blocks' sizes are the plan's) and
        taken again by the same use at each update: the k-th of a shape in an update is its own."""
        key = (use, shape, np.dtype(dtype).str, device)
        self.taken[key] = k = self.taken.get(key, -1) + 1
        made = self.copies.scratch
        if (key, k) not in made:
            made[key, k] = self.cs.device_empty(shape, dtype) if device else np.empty(shape, dtype)
        return made[key, k]

    def _device(self, block):
        """A received block on the device (see empty)."""
        if self.be.direct:
            return block
        dev = self._scratch("placed", block.shape, block.dtype, True)
        self.cs.upload(np.ascontiguousarray(block), dev)
        return dev

    def empty(self, shape, dtype):
        """A receive buffer of a block from another rank (see send)."""
        return self._scratch("receive", tuple(shape), dtype, self.be.direct)

    def _gather(self, buf, idx, names, shift, sign):
        """Rows idx of the named fields into the device block buf (under the rows' maps)."""
        for name, c, w in self.p.columns(names)[0]:
            self.cs.copy_rows(len(idx), buf, 0, c, self._field(name), 0, w, idx, *map_of(name, shift, sign))

    def image(self, start, idx, names, shift, sign):
        """This rank's own images of the named fields: one launch for the fields of each type."""
        by_type = {}
        for name in names:
            by_type.setdefault(FIELDS[name][0], []).append(name)
        for group in by_type.values():
            self.cs.copy_images(len(idx), start, [self._field(f) for f in group], idx, shift,
                                group.index("x") if "x" in group else -1, sign,
                                [FIELDS[f][1] for f in group])
        self.copies.wrote(Key("P", f) for f in names)

    def place(self, start, block, names):
        blk = self._device(block)
        for name, c, w in self.p.columns(names)[0]:
            self.cs.copy_rows(len(block), self._field(name), start, 0, blk, c, w)
        self.copies.wrote(Key("P", f) for f in names)

    def assemble(self, keep, incoming, ghosts):
        """The new layout of Particles.set_owned_and_ghosts, every field on the device: kept rows
        gathered, migrated blocks (all fields) and other ranks' ghost blocks placed, this rank's
        images (Image: periodic, reflected) copied, the rates' ghost rows zero."""
        p = self.p
        old = {f: self._field(f) for f in FIELDS}
        n_keep = len(range(p.n_own)[keep]) if isinstance(keep, slice) else len(keep)
        keep_dev = None if isinstance(keep, slice) else keep
        blocks = [(self._device(b), p.columns(FIELDS)[0]) for b in incoming if len(b)]
        blocks += [b if isinstance(b, Image) else (self._device(b), p.columns(GHOST_FIELDS)[0])
                   for b in ghosts if len(b)]
        p.n_own = n_keep + sum(len(b) for b in incoming)
        n = p.n_own + sum(len(b) for b in ghosts)
        for f in FIELDS:
            src = old.pop(f)        # freed with its replacement: one field's two copies at a time
            new = self.cs.device_zeros((n, src.shape[1]), src.dtype)
            self.cs.copy_rows(n_keep, new, 0, 0, src, 0, src.shape[1], keep_dev)
            start = n_keep
            for b in blocks:
                if isinstance(b, Image):
                    if f in GHOST_FIELDS:
                        self.cs.copy_rows(len(b), new, start, 0, src, 0, src.shape[1], b.idx,
                                          *map_of(f, b.shift, b.sign))
                    start += len(b)
                    continue
                blk, cols = b
                for name, c, w in cols:
                    if name == f:
                        self.cs.copy_rows(blk.shape[0], new, start, 0, blk, c, w)
                start += blk.shape[0]
            self._replace(f, new)

    def reorder(self, idx):
        """The owned particles idx (a device array), in that order, and no ghosts (Particles.keep_owned)."""
        p = self.p
        old = {f: self._field(f) for f in FIELDS}
        p.n_own = len(idx)
        for f in FIELDS:
            src = old.pop(f)
            new = self.cs.device_empty((p.n_own, src.shape[1]), src.dtype)
            self.cs.copy_rows(p.n_own, new, 0, 0, src, 0, new.shape[1], idx)
            self._replace(f, new)

    def reference(self):
        """xr = x on the device."""
        x = self._field("x")
        self.cs.copy_rows(x.shape[0], self._field("xr"), 0, 0, x, 0, x.shape[1])
        self.copies.wrote([Key("P", "xr")])

    def _replace(self, f, new):
        """Field f's device array replaced by `new` (rows x columns); the host's becomes an array
        of its shape, filled at a sync."""
        shape = (new.shape[0], self.p.dim) if FIELDS[f][1] else (new.shape[0],)
        host = np.empty(shape, FIELDS[f][0])
        setattr(self.p, f, host)
        self.copies.put(Key("P", f), host, new.reshape(shape))


def _lists_bytes(p, pairs):
    """The device bytes of particles p's fields and of neighbour lists of `pairs` entries."""
    return (sum(getattr(p, f).nbytes for f in FIELDS) + (p.n_own + 1) * 8 + p.n_own * 8
            + 2 * pairs * np.dtype(neighbours.NBR).itemsize)

