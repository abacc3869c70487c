"""Cell lists and neighbour lists in the canonical order of DESIGN §5.

Cells live on one global grid (origin and size fixed by the case, never by
the rank), so the linear cell index is the same on every rank.  Each owned
particle's neighbours are listed by increasing global cell index, and by
global id within a cell: any rank that holds the same particles lists them in
the same order, which makes N-rank sums bitwise equal to 1-rank sums.
"""
import numpy as np
from numba import njit, prange


class Grid:
    """The global cell grid: cells of edge `cell` from `origin`, `dims` per axis (3 entries; 2D has dims[2] = 1)."""

    def __init__(self, origin, extent, cell):
        d = len(origin)
        self.dim = d
        self.cell = float(cell)
        self.origin = np.zeros(3)
        self.origin[:d] = origin
        self.dims = np.ones(3, dtype=np.int64)
        self.dims[:d] = np.maximum(1, np.ceil(np.asarray(extent) / cell).astype(np.int64))


class NeighbourList:
    """CSR list: neighbours of owned particle i are nbr[start[i]:start[i+1]], self excluded."""

    def __init__(self, start, nbr, x_ref):
        self.start = start
        self.nbr = nbr
        self.x_ref = x_ref  # owned positions when built, to check the skin

    @property
    def pairs(self):
        return self.nbr.size


@njit(cache=True)
def _cell_coords(x, origin, cell, dims):
    n, d = x.shape
    cc = np.zeros((n, 3), dtype=np.int64)
    for i in range(n):
        for a in range(d):
            c = int(np.floor((x[i, a] - origin[a]) / cell))
            if c < 0 or c >= dims[a]:
                return cc, i
            cc[i, a] = c
    return cc, -1


@njit(parallel=True, cache=True)
def _count(x, n_own, cc, lo, ldims, cstart, cend, order, r2):
    n, d = x.shape
    counts = np.zeros(n_own, dtype=np.int64)
    for i in prange(n_own):
        k = 0
        for dz in range(-1, 2) if ldims[2] > 1 else range(0, 1):
            cz = cc[i, 2] - lo[2] + dz
            if cz < 0 or cz >= ldims[2]:
                continue
            for dy in range(-1, 2):
                cy = cc[i, 1] - lo[1] + dy
                if cy < 0 or cy >= ldims[1]:
                    continue
                for dx in range(-1, 2):
                    cx = cc[i, 0] - lo[0] + dx
                    if cx < 0 or cx >= ldims[0]:
                        continue
                    c = cx + ldims[0] * (cy + ldims[1] * cz)
                    for s in range(cstart[c], cend[c]):
                        j = order[s]
                        if j == i:
                            continue
                        rr = 0.0
                        for a in range(d):
                            t = x[i, a] - x[j, a]
                            rr += t * t
                        if rr < r2:
                            k += 1
        counts[i] = k
    return counts


@njit(parallel=True, cache=True)
def _fill(x, n_own, cc, lo, ldims, cstart, cend, order, r2, start, nbr):
    n, d = x.shape
    for i in prange(n_own):
        k = start[i]
        for dz in range(-1, 2) if ldims[2] > 1 else range(0, 1):
            cz = cc[i, 2] - lo[2] + dz
            if cz < 0 or cz >= ldims[2]:
                continue
            for dy in range(-1, 2):
                cy = cc[i, 1] - lo[1] + dy
                if cy < 0 or cy >= ldims[1]:
                    continue
                for dx in range(-1, 2):
                    cx = cc[i, 0] - lo[0] + dx
                    if cx < 0 or cx >= ldims[0]:
                        continue
                    c = cx + ldims[0] * (cy + ldims[1] * cz)
                    for s in range(cstart[c], cend[c]):
                        j = order[s]
                        if j == i:
                            continue
                        rr = 0.0
                        for a in range(d):
                            t = x[i, a] - x[j, a]
                            rr += t * t
                        if rr < r2:
                            nbr[k] = j
                            k += 1


def build(x, gid, n_own, grid: Grid, radius):
    """Neighbour list of the owned particles among all local particles (owned and ghosts) within `radius`."""
    cc, bad = _cell_coords(x, grid.origin, grid.cell, grid.dims)
    if bad >= 0:
        raise RuntimeError(f"particle gid {gid[bad]} at {x[bad].tolist()} is outside the cell grid")
    lo = cc.min(axis=0)
    ldims = cc.max(axis=0) - lo + 1
    local = (cc[:, 0] - lo[0]) + ldims[0] * ((cc[:, 1] - lo[1]) + ldims[1] * (cc[:, 2] - lo[2]))
    # sort by (cell, gid): the local linear index orders cells as the global one does
    order = np.lexsort((gid, local)).astype(np.int64)
    ncell = int(np.prod(ldims))
    sorted_cells = local[order]
    cstart = np.searchsorted(sorted_cells, np.arange(ncell), side="left").astype(np.int64)
    cend = np.searchsorted(sorted_cells, np.arange(ncell), side="right").astype(np.int64)
    r2 = radius * radius
    counts = _count(x, n_own, cc, lo, ldims, cstart, cend, order, r2)
    start = np.zeros(n_own + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    nbr = np.empty(start[-1], dtype=np.int64)
    _fill(x, n_own, cc, lo, ldims, cstart, cend, order, r2, start, nbr)
    return NeighbourList(start, nbr, x[:n_own].copy())
