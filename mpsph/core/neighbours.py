"""Cell lists and neighbour lists in the canonical order of docs/model.md §7.

Cells live on one global grid (origin and size fixed by the case, never by
the rank), so the linear cell index is the same on every rank.  Each owned
particle's neighbours are listed by increasing global cell index, and by
global id within a cell: any rank that holds the same particles lists them in
the same order, which makes N-rank sums bitwise equal to 1-rank sums.
"""
import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from mpsph.core.particles import FLUID
from mpsph.core.static import static, value

NBR = np.int32      # the lists hold local indices: half the memory traffic of int64


class Grid:
    """The global cell grid: cells of edge `cell` from `origin`, `dims` per axis (3 entries; 2D has dims[2] =
    1)."""

    def __init__(self, origin, extent, cell):
        d = len(origin)
        self.dim = d
        self.cell = float(cell)
        self.origin = np.zeros(3)
        self.origin[:d] = origin
        self.dims = np.ones(3, dtype=np.int64)
        self.dims[:d] = np.maximum(1, np.ceil(np.asarray(extent) / cell).astype(np.int64))

    def cells(self, x, gid=None):
        """Cell coordinates (n, 3) of positions x; a position outside the grid is an error."""
        cc, bad = _cell_coords(x, self.origin, self.cell, self.dims)
        if bad >= 0:
            who = f"particle gid {gid[bad]}" if gid is not None else "a position"
            raise RuntimeError(f"{who} at {x[bad].tolist()} is outside the cell grid")
        return cc

    def histogram(self, x, weights, out=None):
        """Sum of `weights` per cell (a dense array of shape dims), added into `out` when given."""
        cc = self.cells(x)
        w = np.zeros(tuple(int(k) for k in self.dims)) if out is None else out
        np.add.at(w, (cc[:, 0], cc[:, 1], cc[:, 2]), weights)
        return w


class NeighbourList:
    """CSR list: neighbours of owned particle i are nbr[start[i]:start[i+1]], self excluded;
    `near` and `n_near`, the room for those within the kernel's support, are the number
    density's to fill (mpsph.sph.model.Pairs)."""

    def __init__(self, start, nbr):
        self.start = start
        self.nbr = nbr
        self.near = np.empty_like(nbr)
        self.n_near = np.zeros(start.size - 1, dtype=np.int64)

    @property
    def pairs(self):
        return self.nbr.size


@njit(inline="always", cache=True)
def cell_of(i, x, origin, cell, dims, cc):
    """Cell coordinates of particle i into cc[i]; False when it lies outside the grid."""
    for a in range(x.shape[1]):
        c = int(math.floor((x[i, a] - origin[a]) / cell))
        if c < 0 or c >= dims[a]:
            return False
        cc[i, a] = c
    return True


@njit(cache=True)
def _cell_coords(x, origin, cell, dims):
    cc = np.zeros((x.shape[0], 3), dtype=np.int64)
    for i in range(x.shape[0]):
        if not cell_of(i, x, origin, cell, dims, cc):
            return cc, i
    return cc, -1


@njit(inline="always", cache=True)
def _count_run(cand, a, b, xi0, xi1, xi2, r2, d):
    """How many of the candidates a..b lie within sqrt(r2): branch-free, so that it vectorises."""
    n = 0
    for t in range(a, b):
        u0 = cand[0, t] - xi0
        u1 = cand[1, t] - xi1
        u2 = (cand[2, t] - xi2) if d > 2 else 0.0
        n += 1 if u0 * u0 + u1 * u1 + u2 * u2 < r2 else 0
    return n


@njit(inline="always", cache=True)
def _fill_run(cand, slot, a, b, xi0, xi1, xi2, r2, d, i, nbr, k):
    """List the candidates a..b within sqrt(r2) (i itself aside) from nbr[k] on; the next k."""
    for t in range(a, b):
        u0 = cand[0, t] - xi0
        u1 = cand[1, t] - xi1
        u2 = (cand[2, t] - xi2) if d > 2 else 0.0
        if u0 * u0 + u1 * u1 + u2 * u2 < r2:
            j = slot[t]
            if j != i:
                nbr[k] = j
                k += 1
    return k


# What the pair scan reads (pairs_item): the positions, kinds and cell coordinates of the local
# particles; the local cell grid (its first cell and size per axis); the positions sorted by
# (cell, gid, position) as (3, n) rows, their local indices and each cell's first slot, the same
# of the fluid alone; the squared radius and the dimension (static, mpsph.core.static).
Cells = namedtuple("Cells", "x kind cc lo ldims xs order cstart xs_f order_f cstart_f r2 dim")


@njit(inline="always", cache=True)
def pairs_item(i, fill, C, start, out):
    """Count (fill=False, into out[i + 1]) or list (fill=True, into out from start[i]) the
    neighbours of owned particle i.

    C.xs holds the positions sorted by (cell, gid, position), C.order maps a sorted slot back to
    its local index and C.cstart[c] is the first slot of cell c: the three cells of a row along x are one
    contiguous run of candidates.  A wall particle lists fluid neighbours only, all its stages
    need, so it scans the same arrays of the fluid alone (xs_f, order_f, cstart_f), which hold
    them in the same order, and skips the other wall particles around it.  A fluid particle
    counts itself among its candidates; the count takes it off afterwards."""
    d = value(C.dim)
    lo, ldims, cc = C.lo, C.ldims, C.cc
    nz = 3 if ldims[2] > 1 else 1
    oz = 1 if ldims[2] > 1 else 0
    k = start[i] if fill else 0
    wall = C.kind[i] != FLUID
    cand, slot, first = (C.xs_f, C.order_f, C.cstart_f) if wall else (C.xs, C.order, C.cstart)
    xi0 = C.x[i, 0]
    xi1 = C.x[i, 1]
    xi2 = C.x[i, 2] if d > 2 else 0.0
    cx = cc[i, 0] - lo[0]
    cy0 = cc[i, 1] - lo[1]
    cz0 = cc[i, 2] - lo[2]
    x_first = max(cx - 1, 0)
    x_last = min(cx + 1, ldims[0] - 1)
    for dz in range(nz):
        cz = cz0 + dz - oz
        if cz < 0 or cz >= ldims[2]:
            continue
        for dy in range(3):
            cy = cy0 + dy - 1
            if cy < 0 or cy >= ldims[1]:
                continue
            row = ldims[0] * (cy + ldims[1] * cz)
            a, b = first[row + x_first], first[row + x_last + 1]
            if fill:
                k = _fill_run(cand, slot, a, b, xi0, xi1, xi2, C.r2, d, i, out, k)
            else:
                k += _count_run(cand, a, b, xi0, xi1, xi2, C.r2, d)
    if not fill:
        out[i + 1] = k - (0 if wall else 1)


@njit(parallel=True, cache=True)
def _pairs(n_own, fill, C, start, out):
    """pairs_item for every owned particle (the GPU's kernel: mpsph.gpu.neighbours)."""
    for i in prange(n_own):
        pairs_item(i, fill, C, start, out)


def build(x, gid, kind, n_own, grid: Grid, radius):
    """Neighbour list of the owned particles among all local particles (owned and ghosts) within
    `radius`: every neighbour for fluid particles, the fluid ones for wall particles."""
    if x.shape[0] == 0:  # a rank may own nothing (before a rebalance)
        return NeighbourList(np.zeros(n_own + 1, dtype=np.int64), np.zeros(0, dtype=NBR))
    cc = grid.cells(x, gid)
    lo = cc.min(axis=0)
    ldims = cc.max(axis=0) - lo + 1
    local = (cc[:, 0] - lo[0]) + ldims[0] * ((cc[:, 1] - lo[1]) + ldims[1] * (cc[:, 2] - lo[2]))
    # sort by (cell, gid, position: a particle's reflections share its gid): the local linear index
    # orders cells as the global one does
    order = np.lexsort((*x.T[::-1], gid, local)).astype(np.int64)
    cells = np.arange(int(np.prod(ldims)) + 1)
    fluid = kind[order] == FLUID
    order_f = order[fluid]
    cstart = np.searchsorted(local[order], cells, side="left").astype(np.int64)
    cstart_f = np.searchsorted(local[order_f], cells, side="left").astype(np.int64)
    C = Cells(x, kind, cc, lo, ldims, np.ascontiguousarray(x[order].T), order, cstart,
              np.ascontiguousarray(x[order_f].T), order_f, cstart_f, radius * radius, static(x.shape[1]))
    start = np.zeros(n_own + 1, dtype=np.int64)
    _pairs(n_own, False, C, start, start)
    np.cumsum(start, out=start)
    nbr = np.empty(start[-1], dtype=NBR)
    _pairs(n_own, True, C, start, nbr)
    return NeighbourList(start, nbr)


def spatial_order(x, gid, kind, grid: Grid):
    """A permutation of particles: fluid before walls, each by (global cell, gid).  Storing
    particles so keeps neighbours close in memory; results do not depend on it (docs/model.md §7)."""
    cc = grid.cells(x, gid)
    lin = cc[:, 0] + grid.dims[0] * (cc[:, 1] + grid.dims[1] * cc[:, 2])
    return np.lexsort((gid, lin, kind != 0))
