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

from mpsph.core.particles import FIELDS, Image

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
        any rank when `everyone`, after a new partition).  Drops the ghosts.  `rows` (a
        mpsph.decomposition.rows.Rows) takes the decisions (decomposition.decide) and moves the
        particles' rows where they are, on the host or on a GPU."""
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
        periodic images are copied in place, without packing.  `rows` (a mpsph.decomposition.rows.Rows)
        makes the copies, on the host or on a GPU."""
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
