"""Ghost particles and the halo plan.

`Halo.rebuild` wraps owned particles into the periodic box, drops the old
ghosts and appends new ones: copies of owned particles within `width` of a
periodic face, shifted by the period (images of images give the corner and
edge copies).  The plan (`src`, `shift`) is kept until the next rebuild and
every field update reuses it, so a ghost is always a bitwise copy of its owner
(positions: owner plus an exact period shift).
"""
import numpy as np


class Halo:
    def __init__(self, lo, size, periodic, width):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.size = np.asarray(size, dtype=np.float64)
        self.periodic = tuple(bool(p) for p in periodic)
        self.width = float(width)
        self.src = np.zeros(0, dtype=np.int64)
        self.shift = np.zeros((0, len(self.size)))

    def wrap(self, x):
        for a, per in enumerate(self.periodic):
            if per:
                lo, L = self.lo[a], self.size[a]
                xa = x[:, a]
                below = xa < lo
                xa[below] += L
                above = xa >= lo + L
                xa[above] -= L

    def plan(self, x_own):
        """Owner index and shift of every ghost, in a fixed order (axis by axis, low face first)."""
        d = x_own.shape[1]
        src = np.arange(x_own.shape[0], dtype=np.int64)
        shift = np.zeros((x_own.shape[0], d))
        pos = x_own.copy()
        g_src, g_shift = [], []
        for a, per in enumerate(self.periodic):
            if not per:
                continue
            lo, L = self.lo[a], self.size[a]
            new_src, new_shift = [], []
            for mask, sgn in ((pos[:, a] < lo + self.width, 1.0), (pos[:, a] >= lo + L - self.width, -1.0)):
                s = shift[mask].copy()
                s[:, a] += sgn * L
                new_src.append(src[mask])
                new_shift.append(s)
            add_src = np.concatenate(new_src)
            add_shift = np.concatenate(new_shift)
            g_src.append(add_src)
            g_shift.append(add_shift)
            src = np.concatenate((src, add_src))
            shift = np.concatenate((shift, add_shift))
            pos = x_own[src] + shift
        if not g_src:
            return np.zeros(0, dtype=np.int64), np.zeros((0, d))
        return np.concatenate(g_src), np.concatenate(g_shift)

    def rebuild(self, particles):
        """Wrap, then rebuild the ghost block and the plan."""
        self.wrap(particles.x[: particles.n_own])
        self.src, self.shift = self.plan(particles.x[: particles.n_own])
        particles.set_ghosts(self.src, self.shift)

    def update(self, particles, names):
        """Refresh ghost copies of the named fields from their owners."""
        n_own = particles.n_own
        for name in names:
            a = getattr(particles, name)
            a[n_own:] = a[self.src]
            if name == "x":
                a[n_own:] += self.shift
