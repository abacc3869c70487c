"""The neighbour build on a GPU: the cell sort in the canonical order (cell, then global
id, then position) and the pair scan of mpsph.core.neighbours, on device copies of the positions,
kinds and global ids.

The lists are those neighbours.build makes on the host, entry for entry.  The pair scan is the
same item (neighbours.pairs_item) in one thread per owned particle.  The sort is a counting sort,
since (cell, gid, position) keys allow one order only: count each cell's particles, place them at
their cell's slots in any order (atomics), then order each cell's few by gid and position, one
thread per cell.  The
offsets (each cell's first slot, each particle's first neighbour) are prefix sums on the device
(`scan`); only the grid's bounds, the fluid's count and the number of pairs cross to the host, to
size arrays.

As in mpsph.gpu.stages, the kernels take their arrays in one bundle, which the simulator passes
through as host arrays to the CPU-compiled bodies they call (cell_of, pairs_item's runs).
"""
import functools
from collections import namedtuple

import numpy as np
from numba import cuda

from mpsph.core import neighbours
from mpsph.core.particles import FLUID
from mpsph.core.static import static
from mpsph.gpu import stages as cs
from mpsph.gpu.stages import device_empty, device_zeros, launch_grid

# the cell coordinates of the particles and their grid; the bounds found (lo 0..2, hi 3..5) and
# the first particle outside the grid (n when none)
Locate = namedtuple("Locate", "x origin cell dims cc bounds bad")
# each particle's local cell, the cells' counts then first slots (index c + 1: the prefix sums
# make them the first slots of cells c + 1), the slots taken so far, the sorted local indices;
# each also of the fluid alone (_f)
Sort = namedtuple("Sort", "x gid kind cc lo ldims local cstart taken order cstart_f taken_f order_f xs xs_f")
# an array prefix-summed in chunks and the chunks' sums
Scan = namedtuple("Scan", "a sums")
# the pair scan's offsets and what its pass writes (start itself when counting, nbr when listing)
Out = namedtuple("Out", "start out")

CHUNK = 256     # entries one thread of the prefix sum adds up


@cuda.jit
def _locate(n, A):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        if neighbours.cell_of(i, A.x, A.origin, A.cell, A.dims, A.cc):
            for a in range(3):
                cuda.atomic.min(A.bounds, a, A.cc[i, a])
                cuda.atomic.max(A.bounds, 3 + a, A.cc[i, a])
        else:
            cuda.atomic.min(A.bad, 0, i)


@cuda.jit
def _count(n, S):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        c = (S.cc[i, 0] - S.lo[0]) + S.ldims[0] * (
            (S.cc[i, 1] - S.lo[1]) + S.ldims[1] * (S.cc[i, 2] - S.lo[2])
        )
        S.local[i] = c
        cuda.atomic.add(S.cstart, c + 1, 1)
        if S.kind[i] == FLUID:
            cuda.atomic.add(S.cstart_f, c + 1, 1)


@cuda.jit
def _place(n, S):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        c = S.local[i]
        S.order[S.cstart[c] + cuda.atomic.add(S.taken, c, 1)] = i
        if S.kind[i] == FLUID:
            S.order_f[S.cstart_f[c] + cuda.atomic.add(S.taken_f, c, 1)] = i


@cuda.jit(device=True, inline="always")
def _after(i, j, gid, x):
    """Whether row i sorts after row j: by gid, then (a particle's reflections share its gid) by
    position, axis by axis."""
    if gid[i] != gid[j]:
        return gid[i] > gid[j]
    for a in range(x.shape[1]):
        if x[i, a] != x[j, a]:
            return x[i, a] > x[j, a]
    return False


@cuda.jit(device=True, inline="always")
def _by_gid(order, a, b, gid, x):
    """order[a:b] by increasing gid, then position (insertion sort: a cell holds a few tens of
    particles)."""
    for t in range(a + 1, b):
        j = order[t]
        s = t
        while s > a and _after(order[s - 1], j, gid, x):
            order[s] = order[s - 1]
            s -= 1
        order[s] = j


@cuda.jit
def _sort_cells(ncell, S):
    for c in range(cuda.grid(1), ncell, cuda.gridsize(1)):
        _by_gid(S.order, S.cstart[c], S.cstart[c + 1], S.gid, S.x)
        _by_gid(S.order_f, S.cstart_f[c], S.cstart_f[c + 1], S.gid, S.x)


@cuda.jit
def _gather(n, nf, S):
    for t in range(cuda.grid(1), n, cuda.gridsize(1)):
        for a in range(S.xs.shape[0]):
            S.xs[a, t] = S.x[S.order[t], a]
            if t < nf:
                S.xs_f[a, t] = S.x[S.order_f[t], a]


@cuda.jit
def _chunk_sums(n, A):
    for j in range(cuda.grid(1), (n + CHUNK - 1) // CHUNK, cuda.gridsize(1)):
        s = 0
        for t in range(j * CHUNK, min(n, j * CHUNK + CHUNK)):
            s += A.a[t]
        A.sums[j] = s


@cuda.jit
def _chunk_scan(n, A):
    for j in range(cuda.grid(1), (n + CHUNK - 1) // CHUNK, cuda.gridsize(1)):
        s = A.sums[j - 1] if j > 0 else 0
        for t in range(j * CHUNK, min(n, j * CHUNK + CHUNK)):
            s += A.a[t]
            A.a[t] = s


def scan(a, n):
    """a[:n] (int64, on the device) replaced by its inclusive prefix sums: each thread sums a chunk,
    the chunks' sums are prefix-summed the same way, and each thread adds its chunk up from
    the sum before it.  Integer sums: exact in any order."""
    m = (n + CHUNK - 1) // CHUNK
    sums = device_empty((m,), np.int64) if m > 1 else a
    if m > 1:
        _chunk_sums[launch_grid(m)](n, Scan(a, sums))
        scan(sums, m)
    _chunk_scan[launch_grid(m)](n, Scan(a, sums))


def pairs_source():
    """The Python kernel that runs neighbours.pairs_item for owned particles 0..n-1, one thread
    each on a GPU (the item inlined, as mpsph.gpu.stages' are)."""
    body = cs.device_function(neighbours.pairs_item)

    def run(n, fill, C, O):
        for i in range(cuda.grid(1), n, cuda.gridsize(1)):
            body(i, fill, C, O.start, O.out)
    return run


@functools.cache
def pairs_kernel():
    return cuda.jit(pairs_source())


def scalar(dev, i):
    """Entry i of an int64 device array, on the host."""
    out = np.zeros(1, dtype=np.int64)
    cs.download(dev[i:i + 1], out)
    return out[0]


def grid_sort(dx, dgid, dkind, n, grid):
    """The counting sort of device rows < n (positions dx, global ids dgid, kinds dkind) by (cell,
    then gid) in the local bounds of their cells, of all and of the fluid alone (Sort), the
    fluid's count, and the first row outside the grid (n when none: else the Sort is None)."""
    big = np.iinfo(np.int64).max
    # the bounds found and the first row outside, in one array: read back in one transfer
    found = cs.to_device(np.array([big] * 3 + [-big] * 3 + [n], dtype=np.int64))
    cc = device_zeros((n, 3), np.int64)
    _locate[launch_grid(n)](n, Locate(dx, cs.to_device(grid.origin), grid.cell, cs.to_device(grid.dims), cc,
                                      found[:6], found[6:]))
    b = np.zeros(7, dtype=np.int64)
    cs.download(found, b)
    if b[6] < n:
        return None, 0, int(b[6])
    lo, ldims = b[:3], b[3:6] - b[:3] + 1
    ncell = int(np.prod(ldims))

    def zeros(m):
        return device_zeros((m,), np.int64)
    d = dx.shape[1]
    order, xs = device_empty((n,), np.int64), device_empty((d, n))
    # the fluid's order and positions: those of all as placeholders of their types, until it is counted
    S = Sort(dx, dgid, dkind, cc, cs.to_device(lo), cs.to_device(ldims), device_empty((n,), np.int64),
             zeros(ncell + 1), zeros(ncell), order, zeros(ncell + 1), zeros(ncell), order, xs, xs)
    _count[launch_grid(n)](n, S)
    scan(S.cstart, ncell + 1)
    scan(S.cstart_f, ncell + 1)
    nf = int(scalar(S.cstart_f, ncell))
    S = S._replace(order_f=device_empty((max(nf, 1),), np.int64), xs_f=device_empty((d, max(nf, 1))))
    _place[launch_grid(n)](n, S)
    _sort_cells[launch_grid(ncell)](ncell, S)
    _gather[launch_grid(n)](n, nf, S)
    return S, nf, n


def outside(grid, dx, dgid, i):
    """The host's error for device row i, which lies outside the grid (its position and gid
    brought over to name it)."""
    x, gid = np.zeros((1, dx.shape[1])), np.zeros(1, np.int64)
    cs.download(dx[i:i + 1], x)
    cs.download(dgid[i:i + 1], gid)
    grid.cells(x, gid)      # raises, naming the particle


def build(n_own, dx, dgid, dkind, grid, radius, room):
    """The neighbour lists (start, nbr) of neighbours.build, entry for entry, as device arrays, from
    device copies dx, dgid, dkind of the local particles' positions, global ids and kinds (the
    owned ones first).  A particle outside the grid is the host's error.  room(pairs) is called
    with the number of pairs before the list is allocated (the backend's memory check)."""
    n, d = dx.shape
    start = device_zeros((n_own + 1,), np.int64)
    if n == 0:
        room(0)
        return start, device_empty((0,), neighbours.NBR)
    S, _, bad = grid_sort(dx, dgid, dkind, n, grid)
    if bad < n:
        outside(grid, dx, dgid, bad)
    C = neighbours.Cells(
        dx,
        dkind,
        S.cc,
        S.lo,
        S.ldims,
        S.xs,
        S.order,
        S.cstart,
        S.xs_f,
        S.order_f,
        S.cstart_f,
        radius * radius,
        cs.to_device(static(d)),
    )
    kernel = pairs_kernel()
    if n_own:
        kernel[launch_grid(n_own)](n_own, False, C, Out(start, start))
    scan(start, n_own + 1)
    pairs = int(scalar(start, n_own))
    room(pairs)
    nbr = device_empty((pairs,), neighbours.NBR)
    if n_own:
        kernel[launch_grid(n_own)](n_own, True, C, Out(start, nbr))
    return start, nbr
