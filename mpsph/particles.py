"""Particles as a struct of arrays, owned particles first, ghosts after.

Layout: indices [0, n_own) are owned by this rank; [n_own, n) are ghosts,
bitwise copies of owners (on one rank: periodic images).  Every particle has
a global id assigned once at set-up (DESIGN §5).  Wall particles are ordinary
owned particles of kind WALL whose fields are set by the wall stage.
"""
import numpy as np

FLUID = 0
WALL = 1

# Wall thermal condition codes
T_NONE = 0       # fluid
T_DIRICHLET = 1
T_ADIABATIC = 2

# name -> (dtype, per-dimension?)
FIELDS = {
    "x": (np.float64, True),       # position
    "v": (np.float64, True),       # velocity (walls: the no-slip extrapolated velocity)
    "vw": (np.float64, True),      # prescribed wall velocity
    "wn": (np.float64, True),      # wall normal into the fluid (walls)
    "rho": (np.float64, False),
    "p": (np.float64, False),
    "T": (np.float64, False),
    "V": (np.float64, False),      # volume 1/sum W (fluid), m/rho (walls)
    "m": (np.float64, False),
    "wd": (np.float64, False),     # distance of a wall particle behind the wall surface
    "Tw": (np.float64, False),     # Dirichlet wall temperature
    "gid": (np.int64, False),
    "kind": (np.int8, False),
    "tbc": (np.int8, False),       # T_NONE, T_DIRICHLET or T_ADIABATIC
}
# the state the integrator advances (saved at the start of a step)
STATE = ("x", "v", "rho", "T")


class Particles:
    def __init__(self, dim, n_own=0):
        self.dim = dim
        self.n_own = n_own
        for name, (dt, vec) in FIELDS.items():
            setattr(self, name, np.zeros((n_own, dim) if vec else n_own, dtype=dt))

    @property
    def n(self):
        return self.x.shape[0]

    @property
    def n_ghost(self):
        return self.n - self.n_own

    def owned(self, name):
        return getattr(self, name)[: self.n_own]

    def set_ghosts(self, src, shift):
        """Replace the ghost block by copies of owned particles `src`, positions shifted by `shift`."""
        n_own = self.n_own
        for name in FIELDS:
            a = getattr(self, name)
            setattr(self, name, np.concatenate((a[:n_own], a[src])))
        self.x[n_own:] += shift

    def keep_owned(self, idx):
        """Keep the owned particles `idx` (in that order) and drop every ghost."""
        for name in FIELDS:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[idx]))
        self.n_own = len(idx)

    @classmethod
    def concatenate(cls, dim, blocks):
        """Build an owned-only particle set from dicts of arrays (missing fields stay zero)."""
        n = sum(len(b["x"]) for b in blocks)
        p = cls(dim, n)
        start = 0
        for b in blocks:
            k = len(b["x"])
            for name, arr in b.items():
                getattr(p, name)[start:start + k] = arr
            start += k
        return p
