"""Ownership, migration, ghost particles and the halo plan.

Space is cut into one box per rank (decomposition.partition, in cells of a global grid).
`Halo.migrate` wraps owned particles into the periodic box, sends those that left this rank's
box to their new owner, and `Halo.plan_ghosts` sends every rank a copy of each owned particle within
`width` of that rank's box, periodic images included (a rank is its own partner for those).
The plan (which local rows go to which rank, with which shift, and where received rows land) is
kept until the next rebuild and reused by every field update, so a ghost is always a bitwise
copy of its owner (positions: owner plus an exact period shift).  On one rank this is exactly
the periodic-image halo, through the same code.
"""
import itertools
import time

import numpy as np

from mpsph.core.neighbours import spatial_order
from mpsph.core.particles import FIELDS, FLUID, Image

from . import decide
from .exchange import exchange
from .partition import owner_map


class Halo:
    def __init__(self, comm, grid, lo, size, periodic, width):
        self.comm = comm
        self.rank = comm.Get_rank() if comm is not None else 0
        self.nranks = comm.Get_size() if comm is not None else 1
        self.grid = grid
        self.lo = np.asarray(lo, dtype=np.float64)
        self.size = np.asarray(size, dtype=np.float64)
        self.periodic = tuple(bool(p) for p in periodic)
        self.per = np.array(self.periodic[:len(self.size)], dtype=np.bool_)
        self.width = float(width)
        # every combination of -L, 0, +L along the periodic axes
        per = [(-1.0, 0.0, 1.0) if p else (0.0,) for p in self.periodic]
        self.shifts = [np.array(c) * self.size for c in itertools.product(*per)]
        self.send_idx, self.send_shift, self.recv_count = {}, {}, {}
        self.boxes = None
        self.partners = []
        self.comm_time = 0.0      # seconds spent in exchanges (waiting included), for the reports
        self.messages = 0         # point-to-point data messages sent

    # -- the partition ----------------------------------------------------------------
    def set_partition(self, boxes):
        """Install the cell boxes (nranks, 2, 3) of decomposition.partition.rcb."""
        d = len(self.size)
        self.boxes = boxes
        self.owner = owner_map(boxes, self.grid.dims)
        lo = self.grid.origin[:d] + boxes[:, 0, :d] * self.grid.cell
        hi = self.grid.origin[:d] + boxes[:, 1, :d] * self.grid.cell
        for a, per in enumerate(self.periodic):
            if per:  # along a periodic axis particles live in [lo, lo + L): clip the boxes to it
                lo[:, a] = np.clip(lo[:, a], self.lo[a], self.lo[a] + self.size[a])
                hi[:, a] = np.clip(hi[:, a], self.lo[a], self.lo[a] + self.size[a])
        self.box_lo, self.box_hi = lo, hi
        # each rank's box widened by the halo's width, one pair of arrays each (a GPU keeps its copies)
        self.reach = [(np.ascontiguousarray(a - self.width), np.ascontiguousarray(b + self.width))
                      for a, b in zip(lo, hi)]
        # partners: ranks whose widened box meets mine under some shift (symmetric)
        me = self.rank
        self.links = []   # (rank, shift index) pairs that receive copies of my particles
        for r in range(self.nranks):
            for k, s in enumerate(self.shifts):
                if r == me and not np.any(s):
                    continue
                if np.all(lo[me] + s < hi[r] + self.width) and np.all(hi[me] + s > lo[r] - self.width):
                    self.links.append((r, k))
        # the shifts come in pairs +s, -s, so the relation is symmetric: r links to me iff I link to r
        self.partners = sorted({r for r, _ in self.links})

    def owner_of(self, x):
        """The owning rank of each position of x (host array)."""
        return owners_of(x, self.grid, self.owner)

    # -- rebuild: wrap, migrate, ghosts ---------------------------------------------------
    def wrap(self, x):
        """Positions x (host array) into the periodic box, in place (decide.wrap_item)."""
        decide.wrap(x, self.lo, self.size, self.per)

    def migrate(self, particles, rows, everyone=False):
        """Wrap, then move owned particles that left this rank's box to their owner (a partner;
        any rank when `everyone`, after a new partition).  Drops the ghosts.  `rows` takes the
        decisions (decomposition.decide) and moves the particles' rows where they are (HostRows,
        or the CUDA backend's on its GPU, whose blocks for other ranks are device buffers where
        MPI takes them)."""
        p = particles
        n = p.n_own
        rows.wrap(self.lo, self.size, self.per)
        dest = rows.owners(self.grid, self.owner)
        keep = rows.where(dest, self.rank)
        partners = list(range(self.nranks)) if everyone else self.partners
        send = {}
        for r in partners:
            if r != self.rank:
                send[r] = rows.send(rows.where(dest, r), FIELDS, None)
        gone = n - len(keep) - sum(len(b) for b in send.values())
        if gone:
            raise RuntimeError(f"rank {self.rank}: {gone} particles moved beyond the neighbouring ranks")
        ncol = p.columns(FIELDS)[1]
        t0 = time.perf_counter()
        got = exchange(self.comm, partners, send, ncol, empty=rows.empty) if self.nranks > 1 else {}
        self.comm_time += time.perf_counter() - t0
        incoming = [got[r] for r in sorted(got) if r != self.rank]
        rows.assemble(keep, incoming, [])

    def plan_ghosts(self, p, rows):
        """Send each partner copies of the owned particles within `width` of its box; the
        received rows become the ghost block, in partner order (this rank's own periodic images
        copied by `rows`, not packed).  The plan's rows and shifts are `rows`' arrays (a GPU's)."""
        self.send_idx, self.send_shift = {}, {}
        found = iter(rows.inside([(self.shifts[k], *self.reach[r]) for r in self.partners
                                  for rr, k in self.links if rr == r]))     # every link's rows at once
        for r in self.partners:
            parts = [(next(found), self.shifts[k]) for rr, k in self.links if rr == r]
            self.send_idx[r] = rows.join([idx for idx, _ in parts])
            self.send_shift[r] = rows.repeat([(len(idx), s) for idx, s in parts], len(self.size))
        send = {r: rows.send(self.send_idx[r], p.ghost_fields, self.send_shift[r]) for r in self.partners
                if r != self.rank}
        ncol = p.columns(p.ghost_fields)[1]
        t0 = time.perf_counter()
        got = exchange(self.comm, self.partners, send, ncol, empty=rows.empty)
        self.comm_time += time.perf_counter() - t0
        if self.rank in got:
            got[self.rank] = Image(self.send_idx[self.rank], self.send_shift[self.rank])
        self.recv_count = {r: len(got[r]) for r in self.partners}
        rows.assemble(slice(0, p.n_own), [], [got[r] for r in self.partners])

    # -- field updates ---------------------------------------------------------------------
    def update(self, particles, names, rows):
        """Refresh the ghost copies of the named fields from their owners; this rank's own
        periodic images are copied in place, without packing.  `rows` makes the copies: HostRows
        on the particles' own arrays, or the CUDA backend's on the device (mpsph.solver.backends)."""
        p = particles
        if not self.partners:
            return
        others = [r for r in self.partners if r != self.rank]
        send = {r: rows.send(self.send_idx[r], names, self.send_shift[r] if "x" in names else None)
                for r in others}
        ncol = p.columns(names)[1]
        t0 = time.perf_counter()
        got = exchange(self.comm, others, send, ncol, counts=self.recv_count, empty=rows.empty)
        self.comm_time += time.perf_counter() - t0
        self.messages += sum(1 for r in others if len(send[r]))
        start = p.n_own
        for r in self.partners:
            k = self.recv_count[r]
            if k and r == self.rank:
                rows.image(start, self.send_idx[r], names, self.send_shift[r])
            elif k:
                rows.place(start, got[r], names)
            start += k


def owners_of(x, grid, owner, gid=None):
    """The owning rank (owner: cell -> rank) of each position of host array x; one outside the
    grid is the grid's error, naming its particle when the gids are given."""
    dest = np.empty(x.shape[0], dtype=np.int64)
    bad = decide.owners(x, grid.origin, grid.cell, grid.dims, owner, dest)
    if bad >= 0:
        grid.cells(x[bad:bad + 1], None if gid is None else gid[bad:bad + 1])
    return dest


class HostRows:
    """The halo's copies of rows, and a rebuild's decisions and moves of them, on the particles'
    host arrays (the CUDA backend's twin: mpsph.gpu.backend.DeviceRows)."""

    def __init__(self, p):
        self.p = p

    # -- a rebuild's decisions (decomposition.decide), on the owned particles --
    def wrap(self, lo, size, periodic):
        decide.wrap(self.p.x[: self.p.n_own], lo, size, periodic)

    def owners(self, grid, owner):
        """Each owned particle's rank; a particle outside the grid is an error that names it."""
        n = self.p.n_own
        return owners_of(self.p.x[:n], grid, owner, self.p.gid[:n])

    @staticmethod
    def where(dest, r):
        """The rows whose destination is rank r, in order."""
        return np.flatnonzero(dest == r)

    def inside(self, boxes):
        """For each (shift, lo, hi) of `boxes`, the owned rows that, moved by shift, lie in [lo, hi), in
        order."""
        return [decide.inside(self.p.x[: self.p.n_own], shift, lo, hi) for shift, lo, hi in boxes]

    @staticmethod
    def join(parts):
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)

    @staticmethod
    def repeat(parts, d):
        """Rows of d columns: each (count, vector) of parts, the vector count times."""
        return (np.concatenate([np.broadcast_to(s, (k, d)) for k, s in parts]) if parts
                else np.zeros((0, d)))

    def spatial_order(self, grid):
        """The solver's order in memory of the owned particles (neighbours.spatial_order)."""
        p, n = self.p, self.p.n_own
        return spatial_order(p.x[:n], p.gid[:n], p.kind[:n], grid)

    def kinds(self):
        """The owned fluid's rows with their selector (Particles.fluid_rows), and the other kinds' rows."""
        p = self.p
        fluid, fsel = p.fluid_rows()
        return fluid, fsel, np.flatnonzero(p.kind[: p.n_own] != FLUID)

    def assemble(self, keep, incoming, ghosts):
        """The new layout of Particles.set_owned_and_ghosts."""
        self.p.set_owned_and_ghosts(keep, incoming, ghosts)

    def reorder(self, idx):
        """The owned particles idx (in that order), no ghosts (Particles.keep_owned)."""
        self.p.keep_owned(idx)

    def reference(self):
        """The positions taken as the skin test's reference (xr)."""
        self.p.xr[:] = self.p.x

    def send(self, idx, names, shift):
        """Rows idx of the named fields as one block for another rank (positions shifted: shift,
        rows x dim)."""
        return self.p.pack(idx, names, shift=shift)

    # the receive buffers of the blocks from other ranks: on the host here
    empty = staticmethod(np.empty)

    def image(self, start, idx, names, shift):
        """Rows idx of the named fields into rows start.. (positions shifted), in place."""
        k = len(idx)
        for name in names:
            a = getattr(self.p, name)
            a[start:start + k] = a[idx] + shift if name == "x" else a[idx]

    def place(self, start, block, names):
        """A received block of the named fields into rows start.."""
        k = len(block)
        for name, c, w in self.p.columns(names)[0]:
            getattr(self.p, name)[start:start + k] = block[:, c] if w == 1 else block[:, c:c + w]
