"""What a rebuild decides for each particle: its wrap into the periodic box, its owning rank, and
whether it (shifted by a period) lies in a rank's widened box.  Each is an item of one particle,
which the host runs in the numba loops below and a GPU in one thread per particle
(mpsph.gpu.rebuild), so that both backends decide alike, bit for bit.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def wrap_item(i, x, lo, size, periodic):
    """Particle i into [lo, lo + size) along the periodic axes (a position just below lo can round
    to lo + size when moved up: the second test takes it back)."""
    for a in range(x.shape[1]):
        if periodic[a]:
            if x[i, a] < lo[a]:
                x[i, a] += size[a]
            if x[i, a] >= lo[a] + size[a]:
                x[i, a] -= size[a]


@njit(cache=True)
def owner_item(i, x, origin, cell, dims, owner):
    """The rank owning particle i's cell of the partition grid (owner: cell -> rank), or -1 when
    it lies outside the grid (the cell of neighbours.cell_of)."""
    c0 = c1 = c2 = 0
    for a in range(x.shape[1]):
        c = int(math.floor((x[i, a] - origin[a]) / cell))
        if c < 0 or c >= dims[a]:
            return -1
        if a == 0:
            c0 = c
        elif a == 1:
            c1 = c
        else:
            c2 = c
    return owner[c0, c1, c2]


@njit(cache=True)
def inside_item(i, x, sign, shift, lo, hi):
    """Whether particle i under the map x -> sign x + shift lies in the box [lo, hi)."""
    for a in range(x.shape[1]):
        y = sign[a] * x[i, a] + shift[a]
        if y < lo[a] or y >= hi[a]:
            return False
    return True


@njit(cache=True)
def wrap(x, lo, size, periodic):
    for i in range(x.shape[0]):
        wrap_item(i, x, lo, size, periodic)


@njit(cache=True)
def owners(x, origin, cell, dims, owner, dest):
    """dest[i] = the owner of each row of x; the first row outside the grid, or -1."""
    bad = -1
    for i in range(x.shape[0]):
        dest[i] = owner_item(i, x, origin, cell, dims, owner)
        if dest[i] < 0 and bad < 0:
            bad = i
    return bad


@njit(cache=True)
def inside(x, sign, shift, lo, hi):
    """The rows of x (in order) that, under the map x -> sign x + shift, lie in the box [lo, hi)."""
    out = np.empty(x.shape[0], dtype=np.int64)
    k = 0
    for i in range(x.shape[0]):
        if inside_item(i, x, sign, shift, lo, hi):
            out[k] = i
            k += 1
    return out[:k]
