"""What copies and moves the particles' rows for the halo (decomposition.halo.Halo: its field
updates, a rebuild's migration and ghosts) and for the solver's order in memory: the `Rows`
protocol, which HostRows implements on the particles' host arrays and mpsph.gpu.backend.DeviceRows
on a CUDA backend's device copies of them.  The backend gives the solver one
(mpsph.solver.backends: `halo_rows`); the halo and the solver call nothing else of it.  Row and
index arrays are the implementation's own (host arrays here, device arrays on a GPU): the caller
passes back what it was given.  tests/test_rows.py checks that both define every method with the
protocol's parameters and nothing else public.
"""
from typing import Protocol

import numpy as np

from mpsph.core.neighbours import spatial_order
from mpsph.core.particles import FLUID, mapped

from . import decide
from .halo import owners_of


class Rows(Protocol):
    """The rows of particles `p` (a Particles) where they are kept."""

    # -- a rebuild's decisions (decomposition.decide), on the owned particles --
    def wrap(self, lo, size, periodic):
        """The owned positions wrapped into the box [lo, lo + size) along the periodic axes."""

    def owners(self, grid, owner):
        """Each owned particle's rank (owner: cell -> rank); a particle outside the grid is an
        error that names it."""

    def where(self, dest, r):
        """The rows whose destination (`owners`) is rank r, in order."""

    def inside(self, boxes):
        """For each (sign, shift, lo, hi) of `boxes`, the owned rows that, under the map
        x -> sign x + shift, lie in [lo, hi), in order."""

    def join(self, parts):
        """The row lists `parts` one after another (an empty list of rows when there are none)."""

    def repeat(self, parts, d):
        """Rows of d columns: each (count, vector) of parts, the vector count times."""

    def spatial_order(self, grid):
        """The solver's order in memory of the owned particles (mpsph.core.neighbours.spatial_order)."""

    def kinds(self):
        """The owned fluid's rows with their selector (Particles.fluid_rows), and the other kinds' rows."""

    # -- a rebuild's moves --
    def assemble(self, keep, incoming, ghosts):
        """The new layout of Particles.set_owned_and_ghosts: rows `keep`, the migrated blocks
        `incoming`, then the ghost blocks (an Image: this rank's own periodic images)."""

    def reorder(self, idx):
        """The owned particles idx (in that order), no ghosts (Particles.keep_owned)."""

    def reference(self):
        """The positions taken as the skin test's reference (xr)."""

    # -- the field updates' copies --
    def send(self, idx, names, shift, sign):
        """Rows idx of the named fields as one block for another rank, under the rows' maps
        (mpsph.core.particles.mapped: shift and sign rows x dim, or None)."""

    def empty(self, shape, dtype):
        """A receive buffer of a block from another rank."""

    def image(self, start, idx, names, shift, sign):
        """Rows idx of the named fields into rows start.. under the rows' maps: this rank's own
        images, in place."""

    def place(self, start, block, names):
        """A received block of the named fields into rows start.."""


class HostRows:
    """Rows on the particles' host arrays (the CUDA backend's twin: mpsph.gpu.backend.DeviceRows)."""

    def __init__(self, p):
        self.p = p

    def wrap(self, lo, size, periodic):
        decide.wrap(self.p.x[: self.p.n_own], lo, size, periodic)

    def owners(self, grid, owner):
        n = self.p.n_own
        return owners_of(self.p.x[:n], grid, owner, self.p.gid[:n])

    def where(self, dest, r):
        return np.flatnonzero(dest == r)

    def inside(self, boxes):
        return [decide.inside(self.p.x[: self.p.n_own], sign, shift, lo, hi) for sign, shift, lo, hi in boxes]

    def join(self, parts):
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)

    def repeat(self, parts, d):
        return (np.concatenate([np.broadcast_to(s, (k, d)) for k, s in parts]) if parts
                else np.zeros((0, d)))

    def spatial_order(self, grid):
        p, n = self.p, self.p.n_own
        return spatial_order(p.x[:n], p.gid[:n], p.kind[:n], grid)

    def kinds(self):
        p = self.p
        fluid, fsel = p.fluid_rows()
        return fluid, fsel, np.flatnonzero(p.kind[: p.n_own] != FLUID)

    def assemble(self, keep, incoming, ghosts):
        self.p.set_owned_and_ghosts(keep, incoming, ghosts)

    def reorder(self, idx):
        self.p.keep_owned(idx)

    def reference(self):
        self.p.xr[:] = self.p.x

    def send(self, idx, names, shift, sign):
        return self.p.pack(idx, names, shift=shift, sign=sign)

    def empty(self, shape, dtype):
        return np.empty(shape, dtype)

    def image(self, start, idx, names, shift, sign):
        k = len(idx)
        for name in names:
            a = getattr(self.p, name)
            a[start:start + k] = mapped(name, a[idx], shift, sign)

    def place(self, start, block, names):
        k = len(block)
        for name, c, w in self.p.columns(names)[0]:
            getattr(self.p, name)[start:start + k] = block[:, c] if w == 1 else block[:, c:c + w]
