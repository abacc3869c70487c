"""Ownership, migration, ghost particles and the halo plan.

Space is cut into one box per rank (decomposition.partition, in cells of a global grid).
`Halo.rebuild` wraps owned particles into the periodic box, sends those that left this rank's
box to their new owner (migration), then sends every rank a copy of each owned particle within
`width` of that rank's box, periodic images included (a rank is its own partner for those).
The plan (which local rows go to which rank, with which shift, and where received rows land) is
kept until the next rebuild and reused by every field update, so a ghost is always a bitwise
copy of its owner (positions: owner plus an exact period shift).  On one rank this is exactly
the periodic-image halo, through the same code.
"""
import itertools
import time

import numpy as np
from numba import njit

from mpsph.particles import FIELDS, Image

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
        self.width = float(width)
        d = len(self.size)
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
        cc = self.grid.cells(x)
        return self.owner[cc[:, 0], cc[:, 1], cc[:, 2]]

    # -- rebuild: wrap, migrate, ghosts ---------------------------------------------------
    def wrap(self, x):
        for a, per in enumerate(self.periodic):
            if per:
                lo, L = self.lo[a], self.size[a]
                xa = x[:, a]
                xa[xa < lo] += L
                xa[xa >= lo + L] -= L

    def migrate(self, particles, rows, everyone=False):
        """Wrap, then move owned particles that left this rank's box to their owner (a partner;
        any rank when `everyone`, after a new partition).  Drops the ghosts.  The decisions come
        from the host's positions; `rows` moves the particles' rows (HostRows, or the CUDA
        backend's on its GPU)."""
        p = particles
        n = p.n_own
        self.wrap(p.x[:n])
        dest = self.owner_of(p.x[:n])
        keep = np.flatnonzero(dest == self.rank)
        partners = list(range(self.nranks)) if everyone else self.partners
        send = {}
        for r in partners:
            if r != self.rank:
                idx = np.flatnonzero(dest == r)
                send[r] = rows.pack(idx, FIELDS, None)
        gone = n - len(keep) - sum(len(b) for b in send.values())
        if gone:
            raise RuntimeError(f"rank {self.rank}: {gone} particles moved beyond the neighbouring ranks")
        ncol = p.columns(FIELDS)[1]
        t0 = time.perf_counter()
        got = exchange(self.comm, partners, send, ncol) if self.nranks > 1 else {}
        self.comm_time += time.perf_counter() - t0
        incoming = [got[r] for r in sorted(got) if r != self.rank]
        rows.assemble(keep, incoming, [])

    def plan_ghosts(self, p, rows):
        """Send each partner copies of the owned particles within `width` of its box; the
        received rows become the ghost block, in partner order (this rank's own periodic images
        copied by `rows`, not packed)."""
        n = p.n_own
        x = p.x[:n]
        self.send_idx, self.send_shift = {}, {}
        for r in self.partners:
            idx, sh = [], []
            for rr, k in self.links:
                if rr != r:
                    continue
                s = self.shifts[k]
                sel = _inside(x, s, self.box_lo[r] - self.width, self.box_hi[r] + self.width)
                idx.append(sel)
                sh.append(np.broadcast_to(s, (len(sel), len(s))))
            self.send_idx[r] = np.concatenate(idx) if idx else np.zeros(0, dtype=np.int64)
            self.send_shift[r] = np.concatenate(sh) if sh else np.zeros((0, len(self.size)))
        send = {r: rows.pack(self.send_idx[r], p.ghost_fields, self.send_shift[r]) for r in self.partners
                if r != self.rank}
        ncol = p.columns(p.ghost_fields)[1]
        t0 = time.perf_counter()
        got = exchange(self.comm, self.partners, send, ncol)
        self.comm_time += time.perf_counter() - t0
        if self.rank in got:
            got[self.rank] = Image(self.send_idx[self.rank], self.send_shift[self.rank])
        self.recv_count = {r: len(got[r]) for r in self.partners}
        rows.assemble(slice(0, n), [], [got[r] for r in self.partners])

    # -- field updates ---------------------------------------------------------------------
    def update(self, particles, names, rows):
        """Refresh the ghost copies of the named fields from their owners; this rank's own
        periodic images are copied in place, without packing.  `rows` makes the copies: HostRows
        on the particles' own arrays, or the CUDA backend's on the device (mpsph.backends)."""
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


class HostRows:
    """The halo's copies of rows, and a rebuild's moves of them, on the particles' host arrays."""

    def __init__(self, p):
        self.p = p

    def assemble(self, keep, incoming, ghosts):
        """The new layout of Particles.set_owned_and_ghosts."""
        self.p.set_owned_and_ghosts(keep, incoming, ghosts)

    def reorder(self, idx):
        """The owned particles idx (in that order), no ghosts (Particles.keep_owned)."""
        self.p.keep_owned(idx)

    def reference(self):
        """The positions taken as the skin test's reference (xr)."""
        self.p.xr[:] = self.p.x

    def pack(self, idx, names, shift):
        """Rows idx of the named fields as one host block (positions shifted: shift, rows x dim),
        for a rebuild, whose decisions read the blocks that arrive."""
        return self.p.pack(idx, names, shift=shift)

    # a field update's blocks for MPI (Halo.update), and its receive buffers: on the host here
    send = pack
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


@njit(cache=True)
def _inside(x, shift, lo, hi):
    """The rows of x (in order) that, moved by `shift`, lie in the box [lo, hi): one pass in
    numba for each rank and periodic image, where numpy made three temporaries of x."""
    n, d = x.shape
    out = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        inside = True
        for a in range(d):
            y = x[i, a] + shift[a]
            if y < lo[a] or y >= hi[a]:
                inside = False
                break
        if inside:
            out[k] = i
            k += 1
    return out[:k]
