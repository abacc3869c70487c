"""Initial particles of a case: a Cartesian lattice of fluid in the box and
dummy wall particles, `n_layers` deep, behind every wall face (edges and
corners included).  Nothing lies behind a periodic or a symmetry face: there the
halo's images of the particles in front of it stand (mpsph.decomposition.halo).
Global ids follow the lattice order, fluid first, so they do not depend on the
rank count; the lattice is generated slab by slab, so each rank keeps its own
part without ever holding the whole.
"""
import numpy as np

from mpsph.core.faces import behind, symmetry_faces
from mpsph.core.particles import FLUID, T_ADIABATIC, T_DIRICHLET, T_NONE, WALL, Particles
from mpsph.sph.eos import CLAMP


def layers(case):
    """(dim, 2) wall layers behind each face (axis; low, high): n_layers behind a wall, none behind
    a periodic or a symmetry face."""
    open_ = symmetry_faces(case) | np.asarray(case.periodic[:case.dim])[:, None]
    return np.where(open_, 0, case.n_layers)


def _axes(case):
    """Lattice indices per axis, wall layers included."""
    counts = [int(round(L / case.dx)) for L in case.size]
    return [np.arange(-lo, counts[a] + hi) for a, (lo, hi) in enumerate(layers(case))]


def _slabs(case, rows=8):
    """The lattice in slabs of `rows` index planes along the slowest (last) axis, each slab in
    lattice order (last axis slowest, x fastest): (slab number, point indices, fluid mask)."""
    axes = _axes(case)
    d = case.dim
    size = np.asarray(case.size)
    last = axes[-1]
    for k, lo in enumerate(range(0, len(last), rows)):
        sub = axes[:-1] + [last[lo:lo + rows]]
        idx = np.stack(np.meshgrid(*sub, indexing="ij"), axis=-1).reshape(-1, d)
        idx = idx[np.lexsort(tuple(idx[:, a] for a in range(d)))]
        x = (idx + 0.5) * case.dx
        fluid = np.all((x > 0.0) & (x < size), axis=1)
        yield k, x, fluid


def counts(case):
    """Fluid and wall particles per slab (cheap: no particle fields)."""
    return np.array([(int(f.sum()), int((~f).sum())) for _, _, f in _slabs(case)], dtype=np.int64)


def work_histogram(case, grid, wall_weight, wrap):
    """Work per cell of `grid` of the initial lattice (1 per fluid point, wall_weight per wall
    point), slab by slab; `wrap` folds positions into the periodic box."""
    w = np.zeros(tuple(int(k) for k in grid.dims))
    for _, x, fluid in _slabs(case):
        x = x.copy()
        wrap(x)
        grid.histogram(x, np.where(fluid, 1.0, wall_weight), out=w)
    return w


def build(case, keep=None, start=None) -> Particles:
    """The particles of the case for which keep(x) is true (all when keep is None), built slab
    by slab, so a rank never holds more of the lattice than one slab beyond its own particles.
    Global ids: fluid in lattice order, then walls in lattice order, whatever is kept.  The
    fluid starts as its scene says, or from `start` (a continuation.Source) where given."""
    d, dx = case.dim, case.dx
    per_slab = counts(case)
    n_fluid = int(per_slab[:, 0].sum())
    f_off = np.concatenate(([0], np.cumsum(per_slab[:, 0])))
    w_off = n_fluid + np.concatenate(([0], np.cumsum(per_slab[:, 1])))
    blocks = []
    for k, x, fluid in _slabs(case):
        gid = np.empty(len(x), dtype=np.int64)
        gid[fluid] = f_off[k] + np.arange(int(fluid.sum()))
        gid[~fluid] = w_off[k] + np.arange(int((~fluid).sum()))
        amp = case.model.initial.perturb
        if amp > 0:
            # one stream per slab: the same displacements on any rank count
            rng = np.random.default_rng((12345, k))
            shake = amp * dx * (rng.random((int(fluid.sum()), d)) - 0.5)
            x = x.copy()
            x[fluid] += shake
        if case.model.numerics.density == "summation" and case.do_flow:
            x = x.copy()
            x[:, 1] = case.scene.lattice_heights(case, x[:, 1])
        sel = np.ones(len(x), dtype=bool) if keep is None else keep(x)
        if sel.any():
            blocks.append(_particles(case, x[sel], fluid[sel], gid[sel]))
    if not blocks:
        return Particles(d, 0)
    # fluid first, then walls, each in gid order (the storage order never matters, but it is tidy)
    p = Particles.concatenate(d, blocks)
    order = np.lexsort((p.gid, p.kind != FLUID))
    p.keep_owned(order)
    n_f = int(np.count_nonzero(p.kind == FLUID))
    _initial_flow(case, p, n_f, start)
    return p


def _particles(case, x, fluid, gid):
    """Fields of lattice points x (fluid where `fluid`): walls get their normal, depth and the
    condition of the face they lie behind (deepest penetration, ties to the lower axis)."""
    d, dx = case.dim, case.dx
    n = len(x)
    below, above, axis, side_hi = behind(case.size, x)
    wall = ~fluid
    nvec = below - above
    wd = np.where(wall, np.linalg.norm(nvec, axis=1), 0.0)
    wn = np.where(wall[:, None], nvec / np.where(wd > 0, wd, 1.0)[:, None], 0.0)
    tbc = np.where(wall, T_ADIABATIC, T_NONE).astype(np.int8)
    Tw = np.zeros(n)
    vw = np.zeros((n, d))
    kind = np.where(fluid, FLUID, WALL).astype(np.int8)
    for a in range(d):
        for hi, face_name in ((False, "xyz"[a] + "_lo"), (True, "xyz"[a] + "_hi")):
            sel = wall & (axis == a) & (side_hi == hi)
            face = case.face(face_name)
            if face.temperature != "adiabatic":
                tbc[sel] = T_DIRICHLET
                Tw[sel] = float(face.temperature)
            if face.velocity is not None:
                vw[sel] = face.velocity
    T = np.where(tbc == T_DIRICHLET, Tw, _initial_T(case, x))
    T[fluid] += _T_perturbation(case, x[fluid], gid[fluid])
    phase = np.where(fluid & _in_drop(case, x), 1, 0).astype(np.int8)
    rho0 = np.asarray(case.rho0_ph)[phase]
    return {"x": x, "kind": kind, "tbc": tbc, "Tw": Tw, "vw": vw, "phase": phase,
            "v": vw.copy(), "wn": wn, "wd": wd, "m": rho0 * dx**d, "V": np.full(n, dx**d), "rho": rho0,
            "T": T, "gid": gid}


def linear_start(case):
    """The initial temperature runs linearly in y between the y walls' (initial.T_linear, or a
    scene that starts from conduction), else it is uniform."""
    return case.model.initial.T_linear or case.scene.conduction_start


def _initial_T(case, x):
    if not linear_start(case):
        return np.full(len(x), case.T_init)
    lo, hi = case.face("y_lo").temperature, case.face("y_hi").temperature   # both fixed (validated)
    return float(lo) + (float(hi) - float(lo)) * np.clip(x[:, 1] / case.size[1], 0.0, 1.0)


def _T_perturbation(case, x, gid):
    """initial.T_perturb times sin(pi y/H) times the shape initial.T_mode names: a uniform random
    number in [-1, 1] per particle, a function of its global id alone (the same on any rank
    count), or cos(k x) (3D: times cos(k' z)) of the mode numbers given."""
    ini = case.model.initial
    if ini.T_perturb == 0.0:
        return 0.0
    H = case.size[1]
    envelope = ini.T_perturb * np.sin(np.pi * np.clip(x[:, 1] / H, 0.0, 1.0))
    if ini.T_mode == "random":
        return envelope * (2.0 * uniform(gid) - 1.0)
    shape = np.ones(len(x))
    for m, a in zip(ini.T_mode, (0, 2)):
        k = (2.0 if case.periodic[a] else 1.0) * np.pi * m / case.size[a]
        shape *= np.cos(k * x[:, a])
    return envelope * shape


def uniform(gid, seed=12345):
    """A uniform number in [0, 1) per global id: splitmix64 of (gid, seed), vectorised; the same
    for an id on any rank and in any order."""
    z = gid.astype(np.uint64) + np.uint64((seed * 0x9E3779B97F4A7C15) % 2**64)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z ^= z >> np.uint64(31)
    return (z >> np.uint64(11)).astype(np.float64) * 2.0**-53


def drop_axes(case):
    """Semi-axes of the drop: R each for a circle or sphere, else the given ones scaled to the
    same volume."""
    drop = case.model.geometry.drop
    R = drop.radius
    axes = np.asarray(drop.semi_axes if drop.semi_axes is not None else [R] * case.dim, dtype=np.float64)
    axes *= R / np.prod(axes) ** (1.0 / case.dim)
    return axes


def _in_drop(case, x):
    """Lattice points inside the drop."""
    if case.model.geometry.drop is None:
        return np.zeros(len(x), dtype=bool)
    return np.sum(((x - np.asarray(case.model.geometry.drop.center)) / drop_axes(case)) ** 2, axis=1) < 1.0


def kind_counts(case):
    """Particles of the initial lattice per kind, without building it: {"fluid", "wall"} (the
    lattice is the box's points and its wall layers, `layers`)."""
    n = np.array([int(round(s / case.dx)) for s in case.size])
    fluid = int(np.prod(n))
    return {"fluid": fluid, "wall": int(np.prod(n + layers(case).sum(axis=1))) - fluid}


def phase_counts(case, max_points=2e7):
    """((ambient, drop) fluid particles of the initial lattice, exact): the drop's counted on the
    lattice points of its bounding box, slab by slab; past `max_points` of them, or with a
    perturbed lattice, estimated from its volume (exact = False)."""
    d, dx = case.dim, case.dx
    n = [int(round(s / dx)) for s in case.size]
    fluid = int(np.prod(n))
    drop = case.model.geometry.drop
    if drop is None:
        return (fluid, 0), True
    axes, centre = drop_axes(case), np.asarray(drop.center)
    ranges = [np.arange(max(0, int(np.floor((centre[a] - axes[a]) / dx)) - 1),
                        min(n[a], int(np.ceil((centre[a] + axes[a]) / dx)) + 1)) for a in range(d)]
    points = float(np.prod([len(r) for r in ranges]))
    if points > max_points or case.model.initial.perturb > 0:
        inside = np.pi * np.prod(axes) if d == 2 else 4.0 / 3.0 * np.pi * np.prod(axes)
        inside = int(round(min(inside / dx**d, fluid)))
        return (fluid - inside, inside), False
    inside = 0
    for k in ranges[-1]:
        idx = np.stack(np.meshgrid(*ranges[:-1], [k], indexing="ij"), axis=-1).reshape(-1, d)
        inside += int(np.count_nonzero(_in_drop(case, (idx + 0.5) * dx)))
    return (fluid - inside, inside), True


def _initial_flow(case, p, n_f, start):
    """Initial velocity and pressure of the fluid (and its temperature, from a start), from its
    scene or the start; the density follows from the pressure through the EOS."""
    if start is None:
        pf = case.scene.initial(case, p, n_f)
    else:
        p.v[:n_f], p.T[:n_f], pf = start.onto(case, p.x[:n_f])
    p.p[:n_f] = pf
    if case.do_flow:   # eq. (4) inverted, with its clamp, for each particle's phase
        rho0 = np.asarray(case.rho0_ph)[p.phase[:n_f]]
        P0 = np.asarray(case.P0_ph)[p.phase[:n_f]]
        p.rho[:n_f] = rho0 * np.maximum(pf / P0 + 1.0, CLAMP**7) ** (1.0 / 7.0)
