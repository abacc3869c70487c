"""A rebuild's decisions on a GPU: the wrap into the periodic box, each owned particle's
rank, the halo's selections of rows for each rank, the fluid's and the walls' rows, and the
solver's order in memory, taken on the device's positions, kinds and global ids, so that only
the blocks for other ranks cross to the host (and a few scalars: the counts that size arrays).

Each decision is an item of decomposition.decide, the host's own, in one thread per particle.  A
selection is a stream compaction (a flag per row, their prefix sum, each selected row written at
its count), which keeps the rows in order as the host's np.flatnonzero does.  The order in memory
is the neighbour build's counting sort (mpsph.gpu.neighbours): the fluid by (cell, gid), then
the other kinds by (cell, gid), taken in order from the sort of all.  As in mpsph.gpu.stages,
kernels that call the items take their arrays in one bundle.
"""
from collections import namedtuple

import numpy as np
from numba import cuda

from mpsph.core.particles import FLUID
from mpsph.decomposition import decide
from mpsph.gpu import stages as cs
from mpsph.gpu.neighbours import grid_sort, scalar, scan
from mpsph.gpu.stages import device_empty, launch_grid

_wrap_item = cs.device_function(decide.wrap_item)
_owner_item = cs.device_function(decide.owner_item)
_inside_item = cs.device_function(decide.inside_item)

Wrap = namedtuple("Wrap", "x lo size periodic")
# the owners' map of the partition grid's cells, each particle's owner, the first one outside (n: none)
Owners = namedtuple("Owners", "x origin dims owner dest bad")
Inside = namedtuple("Inside", "x sign shift lo hi flags")
# the rows' kinds (through `rows` when `gathered`) and the flags of the fluid's, the others'
Kinds = namedtuple("Kinds", "kind rows fluid other")
# prefix-summed flags, the values a selected row gives (its index unless `gathered`), the selection
Compact = namedtuple("Compact", "sums values out")


@cuda.jit
def _wrap(n, W):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        _wrap_item(i, W.x, W.lo, W.size, W.periodic)


@cuda.jit
def _owners(n, cell, O):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        r = _owner_item(i, O.x, O.origin, cell, O.dims, O.owner)
        O.dest[i] = r
        if r < 0:
            cuda.atomic.min(O.bad, 0, i)


@cuda.jit
def _equal(n, a, value, flags):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        flags[i] = 1 if a[i] == value else 0


@cuda.jit
def _inside(n, B):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        B.flags[i] = 1 if _inside_item(i, B.x, B.sign, B.shift, B.lo, B.hi) else 0


@cuda.jit
def _kinds(n, gathered, K):
    for t in range(cuda.grid(1), n, cuda.gridsize(1)):
        fluid = K.kind[K.rows[t] if gathered else t] == FLUID
        K.fluid[t] = 1 if fluid else 0
        K.other[t] = 0 if fluid else 1


@cuda.jit
def _lasts(k, n, flags, counts):
    for j in range(cuda.grid(1), k, cuda.gridsize(1)):
        counts[j] = flags[j, n - 1]


@cuda.jit
def _compact(n, gathered, C):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        before = C.sums[i - 1] if i > 0 else 0
        if C.sums[i] > before:
            C.out[before] = C.values[i] if gathered else i


@cuda.jit
def _fill(n, start, out, value):
    for j in range(cuda.grid(1), n, cuda.gridsize(1)):
        for c in range(out.shape[1]):
            out[start + j, c] = value[c]


@cuda.jit
def _arange(n, start, out):
    for j in range(cuda.grid(1), n, cuda.gridsize(1)):
        out[j] = start + j


def select(flags, n, values=None):
    """For each row of flags (k x max(n, 1), int64, device; overwritten), the rows i < n whose flag
    is 1, in order, as a device array (values[i] in their place when `values` is given): every
    row's count is read back in one transfer."""
    k = flags.shape[0]
    if n == 0 or k == 0:
        return [device_empty((0,), np.int64) for _ in range(k)]
    for j in range(k):
        scan(flags[j], n)
    counts = device_empty((k,), np.int64)
    _lasts[launch_grid(k)](k, n, flags, counts)
    host = np.zeros(k, np.int64)
    cs.download(counts, host)
    gathered = values is not None
    out = []
    for j in range(k):
        rows = device_empty((int(host[j]),), np.int64)
        if rows.shape[0]:
            _compact[launch_grid(n)](n, gathered, Compact(flags[j], values if gathered else flags[j], rows))
        out.append(rows)
    return out


def wrap(x, n, lo, size, periodic):
    """Rows < n of device positions x into the periodic box (decide.wrap_item)."""
    if n:
        _wrap[launch_grid(n)](n, Wrap(x, lo, size, periodic))


def owners(x, n, origin, cell, dims, owner):
    """Each row < n's owning rank (decide.owner_item) as a device array, and the first row outside
    the grid (n when none)."""
    dest = device_empty((n,), np.int64)
    bad = cs.to_device(np.array([n], dtype=np.int64))
    if n:
        _owners[launch_grid(n)](n, cell, Owners(x, origin, dims, owner, dest, bad))
    return dest, int(scalar(bad, 0))


def where(a, n, value):
    """The rows < n of device array a equal to value, in order."""
    flags = device_empty((1, max(n, 1)), np.int64)
    if n:
        _equal[launch_grid(n)](n, a, value, flags[0])
    return select(flags, n)[0]


def inside(x, n, boxes):
    """For each (sign, shift, lo, hi) of `boxes`, the rows < n of device positions x that, under
    the map x -> sign x + shift, lie in [lo, hi) (decide.inside_item), their counts read back
    together."""
    flags = device_empty((len(boxes), max(n, 1)), np.int64)
    if n:
        for j, (sign, shift, lo, hi) in enumerate(boxes):
            _inside[launch_grid(n)](n, Inside(x, sign, shift, lo, hi, flags[j]))
    return select(flags, n)


def kinds(kind, n, rows=None):
    """(the fluid's rows, the others') among rows < n (or, given `rows`, among rows[:n], their
    entries in place of their positions), each in order."""
    flags = device_empty((2, max(n, 1)), np.int64)
    gathered = rows is not None
    if n:
        _kinds[launch_grid(n)](n, gathered, Kinds(kind, rows if gathered else flags[0], flags[0], flags[1]))
    return tuple(select(flags, n, rows))


def join(parts, dtype=np.int64):
    """The device arrays `parts` (1D) end to end."""
    out = device_empty((sum(p.shape[0] for p in parts),), dtype)
    start = 0
    for p in parts:
        if p.shape[0]:      # (no reshape of an empty device array)
            cs.copy_rows(p.shape[0], out.reshape(out.shape[0], 1), start, 0, p.reshape(p.shape[0], 1), 0, 1)
        start += p.shape[0]
    return out


def repeat(parts, d):
    """Rows of d columns: for each (count, device vector) of `parts`, the vector count times."""
    out = device_empty((sum(k for k, _ in parts), d))
    start = 0
    for k, value in parts:
        if k:
            _fill[launch_grid(k)](k, start, out, value)
        start += k
    return out


def arange(n):
    """0..n-1 as a device array, made there."""
    out = device_empty((n,), np.int64)
    if n:
        _arange[launch_grid(n)](n, 0, out)
    return out


def spatial_order(x, gid, kind, n, grid):
    """The permutation of neighbours.spatial_order of device rows < n: the fluid by (cell, gid),
    then the other kinds by (cell, gid); and the first row outside the grid (n when none, else
    the order is None)."""
    if n == 0:
        return device_empty((0,), np.int64), 0
    S, nf, bad = grid_sort(x, gid, kind, n, grid)
    if bad < n:
        return None, bad
    _, others = kinds(kind, n, S.order)
    return join([S.order_f[:nf], others]), n
