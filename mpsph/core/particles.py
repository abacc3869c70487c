"""Particles as a struct of arrays, owned particles first, ghosts after.

Layout: indices [0, n_own) are owned by this rank; [n_own, n) are ghosts,
bitwise copies of particles owned by neighbouring ranks, periodic images, and reflections through
symmetry faces (`mapped`).  Every particle has
a global id assigned once at set-up (docs/model.md §7).  Wall particles are ordinary
owned particles of kind WALL whose fields are set by the wall stage.
"""
import numpy as np

FLUID = 0
WALL = 1
# the kind of the dummies earlier revisions put behind a symmetry face, which the halo's reflections
# replace: a checkpoint that holds them is refused at a restart
OLD_MIRROR = 2

# Wall thermal condition codes
T_NONE = 0       # fluid
T_DIRICHLET = 1
T_ADIABATIC = 2

# name -> (dtype, per-dimension?)
FIELDS = {
    "x": (np.float64, True),       # position
    "xr": (np.float64, True),      # position when the neighbour lists were built (the skin test)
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
    "phase": (np.int8, False),     # fluid phase label, constant in time (0 in single-phase scenes)
    "gc": (np.float64, True),      # colour gradient grad C (bi-phase scenes; eq. 8)
    "curv": (np.float64, False),   # interface curvature -div n (eqs 9-10), before the last average
    "tbc": (np.int8, False),       # T_NONE, T_DIRICHLET or T_ADIABATIC
    # the rates of the last evaluation, of owned fluid particles: they travel with a particle (and
    # into checkpoints, with an integrator that starts a step from them: mpsph.solver.integrator)
    "drho": (np.float64, False),   # d(rho)/dt
    "dv": (np.float64, True),      # dv/dt
    "dT": (np.float64, False),     # dT/dt
    "dshift": (np.float64, True),  # transport acceleration per unit background pressure
    # density = "continuity_shift": d(rho) per unit of the shift's factor b (x += b dshift)
    "drho_shift": (np.float64, False),
}
RATES = ("drho", "dv", "dT", "dshift", "drho_shift")
# what a ghost copy carries: not the rates (zero in ghost rows), which no stage reads at a neighbour
GHOST_FIELDS = tuple(name for name in FIELDS if name not in RATES)


class Image:
    """A ghost block that is this rank's own image: owned rows idx under the maps x -> sign x +
    shift (rows x dim each; sign None: all +1), copied where the particles are (on the host, or a
    GPU) instead of through a packed block."""

    def __init__(self, idx, shift, sign=None):
        self.idx, self.shift, self.sign = idx, shift, sign

    def __len__(self):
        return len(self.idx)


def checkpoint_fields(integrator):
    """The fields a checkpoint keeps: all, the rates only for an integrator that starts a step
    from them (mpsph.solver.integrator)."""
    return tuple(FIELDS) if integrator.carries_rates else GHOST_FIELDS


def map_of(name, shift, sign):
    """The (shift, sign) field `name` takes under the rows' maps x -> sign x + shift
    (mpsph.decomposition.halo): the shift for the positions alone, the sign for every vector field
    (None where it takes none)."""
    return (shift if name == "x" else None), (sign if FIELDS[name][1] else None)


def mapped(name, a, shift, sign):
    """Rows `a` of field `name` under the rows' maps (`map_of`): positions mapped, the other vector
    fields reflected (sign None: no reflection; shift None: no shift); scalars as they are."""
    shift, sign = map_of(name, shift, sign)
    if sign is not None:
        a = sign * a
    if shift is not None:
        a = a + shift
    return a


def field_bytes(names, dim):
    """Bytes of one particle's named fields."""
    return sum(np.dtype(FIELDS[n][0]).itemsize * (dim if FIELDS[n][1] else 1) for n in names)


class Particles:
    ghost_fields = GHOST_FIELDS   # what a ghost copy carries (the halo packs these)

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

    def fluid_rows(self):
        """(indices, selector) of the owned fluid particles; the selector is a slice (a view, no
        gather) when they are one leading block, as the solver stores them, else the indices."""
        idx = np.flatnonzero(self.kind[: self.n_own] == FLUID)
        block = idx.size == 0 or (idx[0] == 0 and idx[-1] == idx.size - 1)
        return idx, (slice(0, idx.size) if block else idx)

    def keep_owned(self, idx):
        """Keep the owned particles `idx` (in that order) and drop every ghost."""
        for name in FIELDS:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[idx]))
        self.n_own = len(idx)

    def columns(self, names):
        """(name, first column, width) of each named field in a packed row block."""
        out, c = [], 0
        for name in names:
            k = self.dim if FIELDS[name][1] else 1
            out.append((name, c, k))
            c += k
        return out, c

    def pack(self, idx, names=tuple(FIELDS), shift=None, sign=None):
        """Rows idx of the named fields as one float64 block (exact: ids < 2**53), under the rows'
        maps (`mapped`) when given: what travels to another rank or becomes a ghost."""
        cols, ncol = self.columns(names)
        out = np.empty((len(idx), ncol))
        for name, c, k in cols:
            a = mapped(name, getattr(self, name)[idx], shift, sign)
            out[:, c:c + k] = a.reshape(len(idx), k)
        return out

    def unpack(self, block, names=tuple(FIELDS)):
        cols, _ = self.columns(names)
        out = {}
        for name, c, k in cols:
            dt, vec = FIELDS[name]
            a = block[:, c:c + k]
            out[name] = (a if vec else a[:, 0]).astype(dt)
        return out

    def set_owned_and_ghosts(self, owned_idx, extra_owned, ghosts):
        """New layout: owned rows owned_idx (indices, or a slice: no gather), then the packed
        blocks extra_owned (migrated in, all fields), as owned; then the ghost blocks, packed
        (GHOST_FIELDS; the others zero) or an Image of owned rows (the CUDA backend's twin:
        mpsph.gpu.backend.DeviceRows.assemble)."""
        kept = {name: getattr(self, name)[owned_idx] for name in FIELDS}
        blocks = [self.unpack(b) for b in extra_owned if len(b)]
        n_own = len(kept["x"]) + sum(len(b) for b in extra_owned)
        gblocks = [self._ghost_block(b, GHOST_FIELDS) for b in ghosts if len(b)]
        n_ghost = sum(len(b) for b in ghosts)
        for name, (dt, vec) in FIELDS.items():
            ghost_parts = ([b[name] for b in gblocks] if name in GHOST_FIELDS
                           else [np.zeros((n_ghost, self.dim) if vec else n_ghost, dtype=dt)])
            parts = [kept[name]] + [b[name] for b in blocks] + ghost_parts
            setattr(self, name, np.ascontiguousarray(np.concatenate(parts)))
        self.n_own = n_own

    def _ghost_block(self, b, names):
        """The named fields of a ghost block: a packed one unpacked, an Image's rows gathered (the
        values packing and unpacking them would give)."""
        if not isinstance(b, Image):
            return self.unpack(b, GHOST_FIELDS)
        return {n: mapped(n, getattr(self, n)[b.idx], b.shift, b.sign) for n in names}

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
