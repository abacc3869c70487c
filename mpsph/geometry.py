"""Initial particles of a case: a Cartesian lattice of fluid in the box and
dummy wall particles, `n_layers` deep, behind every wall face (edges and
corners included).  Global ids follow the lattice order, fluid first, so they
do not depend on the rank count.
"""
import math

import numpy as np

from .particles import FLUID, WALL, T_ADIABATIC, T_DIRICHLET, T_NONE, Particles
from .scheme import eos_inverse


def _lattice(case):
    d, dx = case.dim, case.dx
    counts = [int(round(L / dx)) for L in case.size]
    axes = []
    for a in range(d):
        pad = 0 if case.periodic[a] else case.n_layers
        axes.append(np.arange(-pad, counts[a] + pad))
    idx = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    # gid order: z slowest, x fastest
    order = np.lexsort(tuple(idx[:, a] for a in range(d)))
    idx = idx[order]
    return idx, np.asarray(counts)


def build(case) -> Particles:
    d, dx = case.dim, case.dx
    idx, counts = _lattice(case)
    x = (idx + 0.5) * dx
    below = np.maximum(0.0, -x)                       # penetration behind the low faces
    above = np.maximum(0.0, x - np.asarray(case.size))  # and behind the high faces
    pen = np.maximum(below, above)
    is_wall = pen.max(axis=1) > 0.0
    fluid = ~is_wall

    n_f = int(fluid.sum())
    xf = x[fluid]
    xw = x[is_wall]
    # wall normal (into the fluid) and distance behind the wall surface
    nvec = (below - above)[is_wall]
    wd = np.linalg.norm(nvec, axis=1)
    wn = nvec / wd[:, None]
    # the face a dummy belongs to: deepest penetration, ties to the lower axis
    pw = pen[is_wall]
    axis = np.argmax(pw, axis=1)
    side_hi = above[is_wall][np.arange(len(axis)), axis] > 0.0
    tbc = np.full(len(xw), T_ADIABATIC, dtype=np.int8)
    Tw = np.zeros(len(xw))
    vw = np.zeros((len(xw), d))
    for a in range(d):
        for hi, face_name in ((False, "xyz"[a] + "_lo"), (True, "xyz"[a] + "_hi")):
            sel = (axis == a) & (side_hi == hi)
            face = case.face(face_name)
            if face.temperature != "adiabatic":
                tbc[sel] = T_DIRICHLET
                Tw[sel] = float(face.temperature)
            if face.velocity is not None:
                vw[sel] = face.velocity

    m = case.rho0 * dx**d
    T0 = case.T_init
    fluid_blk = {"x": xf, "kind": np.full(n_f, FLUID, np.int8), "tbc": np.full(n_f, T_NONE, np.int8),
                 "T": np.full(n_f, T0), "m": np.full(n_f, m), "V": np.full(n_f, dx**d)}
    wall_blk = {"x": xw, "kind": np.full(len(xw), WALL, np.int8), "tbc": tbc, "Tw": Tw, "vw": vw,
                "v": vw, "wn": wn, "wd": wd, "m": np.full(len(xw), m), "V": np.full(len(xw), dx**d),
                "T": np.where(tbc == T_DIRICHLET, Tw, T0)}
    p = Particles.concatenate(d, [fluid_blk, wall_blk])
    p.gid[:] = np.arange(p.n_own, dtype=np.int64)
    amp = case.model.initial.perturb
    if amp > 0:
        # seeded once for the whole lattice, in gid order: the same on any rank count
        rng = np.random.default_rng(12345)
        p.x[:n_f] += amp * dx * (rng.random((n_f, d)) - 0.5)
    _initial_flow(case, p, n_f)
    return p


def _initial_flow(case, p, n_f):
    """Initial velocity and pressure (hence density through the EOS) of the fluid."""
    xf = p.x[:n_f]
    pf = np.zeros(n_f)
    flow = case.model.physics.flow
    if flow == "taylor-green":
        # u = -U cos(2 pi x) sin(2 pi y), v = U sin(2 pi x) cos(2 pi y) on a unit period
        k = 2.0 * math.pi
        p.v[:n_f, 0] = -np.cos(k * xf[:, 0]) * np.sin(k * xf[:, 1])
        p.v[:n_f, 1] = np.sin(k * xf[:, 0]) * np.cos(k * xf[:, 1])
        pf = -0.25 * case.rho0 * (np.cos(2 * k * xf[:, 0]) + np.cos(2 * k * xf[:, 1]))
    g = np.asarray(case.gravity)
    if np.any(g != 0.0) and flow == "hydrostatic":
        # start from the hydrostatic profile about mid-height, which conserves mass to first order
        mid = 0.5 * np.asarray(case.size)
        pf = case.rho0 * ((xf - mid) @ g)
    p.p[:n_f] = pf
    p.rho[:] = case.rho0
    p.rho[:n_f] = [eos_inverse(q, case.rho0, case.P0) for q in pf] if case.do_flow else case.rho0
