"""The continuity equation (eq. 1): a term of the rates stage, and the kick-drift-kick
integrator's own stage at the half-step velocity."""

from mpsph.core.particles import FLUID
from mpsph.core.static import njit, value
from mpsph.sph.kernels import gradient_factors
from mpsph.sph.loops import Loop
from mpsph.sph.model import EPS2_OVER_H2
from mpsph.sph.vectors import comp, separation


@njit(inline="always", cache=True)
def continuity_term(P, j, vi, u, r, fij, d):
    """Neighbour j's share of sum_j V_j (v_i - v_j) . grad_i W_ij, with the 3-tuples vi = v_i,
    u = v_i - v_j and r = x_i - x_j; a wall particle enters at its own velocity, not at the
    extrapolated one of the no-slip condition."""
    vi0, vi1, vi2 = vi
    u0, u1, u2 = u
    d0, d1, d2 = r
    if P.kind[j] != FLUID:
        u0 = vi0 - P.vw[j, 0]
        u1 = vi1 - P.vw[j, 1]
        u2 = vi2 - comp(P.vw, j, 2, d)
    return P.V[j] * (u0 * d0 + u1 * d1 + u2 * d2) * fij


@njit(inline="always", cache=True)
def continuity_at(i, P, L, M):
    """d(rho_i)/dt = rho_i sum_j V_j (v_i - v_j) . grad_i W_ij (eq. 1) alone, at the positions,
    velocities and volumes held: the kick-drift-kick integrator takes it at the half-step
    velocity before the drift (mpsph.solver.integrator)."""
    x, v = P.x, P.v
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    eps2 = EPS2_OVER_H2 * L.h * L.h
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    vi0, vi1, vi2 = v[i, 0], v[i, 1], comp(v, i, 2, d)
    acc = 0.0
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        fij, fs = gradient_factors(kid, rr, hinv, L.s, eps2)
        acc += continuity_term(P, j, (vi0, vi1, vi2), (vi0 - v[j, 0], vi1 - v[j, 1], vi2 - comp(v, j, 2, d)),
                               (d0, d1, d2), fij, d)
    return P.rho[i] * acc


@njit(inline="always", cache=True)
def continuity_item(k, items, P, L, M, O):
    """Stage continuity at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    drho = O.drho
    i = items[k]
    drho[i] = continuity_at(i, P, L, M)


continuity = Loop(continuity_item)
