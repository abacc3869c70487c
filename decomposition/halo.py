"""Ownership, migration, ghost particles and the halo plan.

Space is cut into one box per rank (decomposition.partition, in cells of a global grid).
`Halo.migrate` wraps owned particles into the periodic box, sends those that left this rank's
box to their new owner, and `Halo.plan_ghosts` sends every rank a copy of each owned particle within
`width` of that rank's box, its images included (a rank is its own partner for those): periodic
images, and the reflections of the particles near a symmetry face through it.  A ghost is its
owner under a map x -> sign x + shift per axis (sign -1 along the axis of a reflection, whose
vector fields change sign there too: docs/model.md §6).  The plan (which local rows go to which
rank, under which map, and where received rows land) is kept until the next rebuild and reused by
every field update, so a ghost is always its owner's exact image (the identity and the periods'
shifts copy it bitwise).  On one rank this is exactly the image halo, through the same code.
"""
import itertools
import time

import numpy as np

from mpsph.core.particles import FIELDS, Image

from . import decide
from .exchange import exchange
from .partition import owner_map


class Halo:
    def __init__(self, comm, grid, lo, size, periodic, width, mirror=None):
        self.comm = comm
        self.rank = comm.Get_rank() if comm is not None else 0
        self.nranks = comm.Get_size() if comm is not None else 1
        self.grid = grid
        self.lo = np.asarray(lo, dtype=np.float64)
        self.size = np.asarray(size, dtype=np.float64)
        self.periodic = tuple(bool(p) for p in periodic)
        self.per = np.array(self.periodic[:len(self.size)], dtype=np.bool_)
        self.width = float(width)
        # the maps (sign, shift): along a periodic axis the shifts -L, 0, +L; along one with a
        # symmetry face the identity and the reflection through each such face (`mirror`: per axis,
        # low and high, as mpsph.core.faces.symmetry_faces gives them)
        mirror = np.zeros((len(self.size), 2), dtype=bool) if mirror is None else np.asarray(mirror)
        self.mirror = mirror
        options = []
        for a, (p, L) in enumerate(zip(self.periodic, self.size)):
            if p:
                options.append([(1.0, -L), (1.0, 0.0), (1.0, L)])
            else:
                faces = (self.lo[a], self.lo[a] + L)
                options.append([(1.0, 0.0)] + [(-1.0, 2.0 * c) for c, m in zip(faces, mirror[a]) if m])
        self.maps = [(np.array([o[0] for o in combo]), np.array([o[1] for o in combo]))
                     for combo in itertools.product(*options)]
        self.reflects = bool(mirror.any())
        self.send_idx, self.send_sign, self.send_shift, self.recv_count = {}, {}, {}, {}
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
            # nothing lies behind a symmetry face: the boxes end there, so that their reflections reach
            # no further behind it than the halo's width
            if self.mirror[a, 0]:
                lo[:, a] = np.maximum(lo[:, a], self.lo[a])
            if self.mirror[a, 1]:
                hi[:, a] = np.minimum(hi[:, a], self.lo[a] + self.size[a])
        self.box_lo, self.box_hi = lo, hi
        # each rank's box widened by the halo's width, one pair of arrays each (a GPU keeps its copies)
        self.reach = [(np.ascontiguousarray(a - self.width), np.ascontiguousarray(b + self.width))
                      for a, b in zip(lo, hi)]
        # partners: ranks whose widened box meets mine under some map (symmetric)
        me = self.rank
        self.links = []   # (rank, map index) pairs that receive copies of my particles
        for r in range(self.nranks):
            for k, (sign, shift) in enumerate(self.maps):
                if r == me and not np.any(shift) and np.all(sign > 0):
                    continue
                a, b = sign * lo[me] + shift, sign * hi[me] + shift
                if (np.all(np.minimum(a, b) < hi[r] + self.width)
                        and np.all(np.maximum(a, b) > lo[r] - self.width)):
                    self.links.append((r, k))
        # the shifts come in pairs +s, -s and a reflection is its own inverse, so the relation is
        # symmetric: r links to me iff I link to r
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
                send[r] = rows.send(rows.where(dest, r), FIELDS, None, None)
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
        received rows become the ghost block, in partner order (this rank's own images copied by
        `rows`, not packed).  The plan's rows, signs and shifts are `rows`' arrays (a GPU's); the
        signs are None where no map reflects."""
        self.send_idx, self.send_sign, self.send_shift = {}, {}, {}
        found = iter(rows.inside([(*self.maps[k], *self.reach[r]) for r in self.partners
                                  for rr, k in self.links if rr == r]))     # every link's rows at once
        d = len(self.size)
        for r in self.partners:
            parts = [(next(found), *self.maps[k]) for rr, k in self.links if rr == r]
            self.send_idx[r] = rows.join([idx for idx, _, _ in parts])
            self.send_shift[r] = rows.repeat([(len(idx), s) for idx, _, s in parts], d)
            self.send_sign[r] = (rows.repeat([(len(idx), g) for idx, g, _ in parts], d) if self.reflects
                                 else None)
        send = {r: rows.send(self.send_idx[r], p.ghost_fields, self.send_shift[r], self.send_sign[r])
                for r in self.partners if r != self.rank}
        ncol = p.columns(p.ghost_fields)[1]
        t0 = time.perf_counter()
        got = exchange(self.comm, self.partners, send, ncol, empty=rows.empty)
        self.comm_time += time.perf_counter() - t0
        if self.rank in got:
            got[self.rank] = Image(self.send_idx[self.rank], self.send_shift[self.rank],
                                   self.send_sign[self.rank])
        self.recv_count = {r: len(got[r]) for r in self.partners}
        rows.assemble(slice(0, p.n_own), [], [got[r] for r in self.partners])

    # -- field updates ---------------------------------------------------------------------
    def update(self, particles, names, rows):
        """Refresh the ghost copies of the named fields from their owners; this rank's own
        images are copied in place, without packing.  `rows` (a mpsph.decomposition.rows.Rows)
        makes the copies, on the host or on a GPU."""
        p = particles
        if not self.partners:
            return
        others = [r for r in self.partners if r != self.rank]
        send = {r: rows.send(self.send_idx[r], names, self.send_shift[r], self.send_sign[r]) for r in others}
        ncol = p.columns(names)[1]
        t0 = time.perf_counter()
        got = exchange(self.comm, others, send, ncol, counts=self.recv_count, empty=rows.empty)
        self.comm_time += time.perf_counter() - t0
        self.messages += sum(1 for r in others if len(send[r]))
        start = p.n_own
        for r in self.partners:
            k = self.recv_count[r]
            if k and r == self.rank:
                rows.image(start, self.send_idx[r], names, self.send_shift[r], self.send_sign[r])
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
