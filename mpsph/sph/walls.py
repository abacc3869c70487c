"""Stage walls (Adami et al. 2012): pressure extrapolated with the body force, no-slip velocity
and temperature extrapolated linearly through the wall surface, from the fluid around each dummy
particle."""
import math

from mpsph.core.particles import FLUID, T_DIRICHLET
from mpsph.core.static import njit, value
from mpsph.sph.eos import eos_inverse
from mpsph.sph.kernels import w as kw
from mpsph.sph.loops import Loop
from mpsph.sph.vectors import comp, separation


@njit(inline="always", cache=True)
def walls_at(i, P, L, M):
    """(p, v0, v1, v2, T, rho, V, phase) of dummy wall particle i from the fluid around it (a
    field the case does not evolve comes back as it is).

    Pressure (Adami 2012): p_w = sum_f (p_f + rho_f b_f . (x_w - x_f)) W / sum_f W, with b_f the
    body acceleration of fluid particle f.  Velocity and a Dirichlet temperature are extrapolated
    linearly through the wall surface: phi_w = phi_wall - (d_w / d_f)(phi_f - phi_wall), with
    d_f the kernel-weighted mean distance of the fluid in front of the wall and the ratio
    capped (Morris et al. 1997); an adiabatic wall copies the fluid temperature.  (A symmetry face
    has no dummies: the halo's reflected images of the fluid stand behind it.)  Bi-phase, the
    dummy takes the phase of most of the fluid around it (kernel-weighted), so that an interface
    meeting the wall goes on through it (the colour gradient sees the whole kernel: a right
    contact angle), and its density from that phase's EOS."""
    v, vw, wd, T, p = P.v, P.vw, P.wd, P.T, P.p
    d = value(M.dim)
    h, T_ref = L.h, M.T_ref
    sw, sp, sT, sdist, sv0, sv1, sv2, sc = wall_sums(i, P, L, M)
    pi, v0, v1, v2, Ti = p[i], v[i, 0], v[i, 1], comp(v, i, 2, d), T[i]
    if sw > 0.0:
        ratio = wd[i] / max(sdist / sw, 1e-12 * h)
        if ratio > M.ratio_cap:
            ratio = M.ratio_cap
        if value(M.flow):
            pi = sp / sw
            v0 = vw[i, 0] - ratio * (sv0 / sw - vw[i, 0])
            v1 = vw[i, 1] - ratio * (sv1 / sw - vw[i, 1])
            v2 = comp(vw, i, 2, d) - ratio * (sv2 / sw - comp(vw, i, 2, d))
        if value(M.energy):
            if P.tbc[i] == T_DIRICHLET:
                Ti = P.Tw[i] - ratio * (sT / sw - P.Tw[i])
            else:
                Ti = sT / sw
    else:
        pi, v0, v1, v2 = 0.0, vw[i, 0], vw[i, 1], comp(vw, i, 2, d)
        if value(M.energy):
            Ti = P.Tw[i] if P.tbc[i] == T_DIRICHLET else T_ref
    ph = 1 if value(M.biphase) and sc > 0.5 * sw else 0
    rho0 = M.rho0_ph[ph]
    rhoi = eos_inverse(pi, rho0, M.P0_ph[ph]) if value(M.flow) else rho0
    # the dummy's mass is the ambient phase's: its volume is that of the lattice either way
    return pi, v0, v1, v2, Ti, rhoi, P.m[i] / rhoi * (rho0 / M.rho0), ph


@njit(inline="always", cache=True)
def wall_sums(i, P, L, M):
    """The kernel-weighted sums over the fluid around wall particle i that walls_at extrapolates
    from: (sum W, of the pressure with the body force's hydrostatic part, of T, of the distance
    in front of the wall, of each velocity component, of the drop phase's W)."""
    x, v, wn, wd, T, rho, p, kind = P.x, P.v, P.wn, P.wd, P.T, P.rho, P.p, P.kind
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    gravity, buoyancy, T_ref = M.gravity, M.buoyancy, M.T_ref
    g0, g1, g2 = gravity[0], gravity[1], (gravity[2] if d > 2 else 0.0)
    b0, b1, b2 = buoyancy[0], buoyancy[1], (buoyancy[2] if d > 2 else 0.0)
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    n0, n1, n2 = wn[i, 0], wn[i, 1], comp(wn, i, 2, d)
    sw = 0.0
    sp = 0.0
    sT = 0.0
    sdist = 0.0
    sv0 = 0.0
    sv1 = 0.0
    sv2 = 0.0
    sc = 0.0
    for k in range(L.start[i], L.start[i + 1]):
        j = L.nbr[k]
        if kind[j] != FLUID:
            continue
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        if rr >= L.r2max:
            continue
        wij = kw(kid, math.sqrt(rr) * hinv, L.s)
        sw += wij
        if value(M.biphase) and P.phase[j] != 0:
            sc += wij
        sdist += (-(d0 * n0 + d1 * n1 + d2 * n2) - wd[i]) * wij
        sT += T[j] * wij
        if value(M.flow):
            dT = T[j] - T_ref
            bdot = (g0 + b0 * dT) * d0 + (g1 + b1 * dT) * d1 + (g2 + b2 * dT) * d2
            sp += (p[j] + rho[j] * bdot) * wij
            sv0 += v[j, 0] * wij
            sv1 += v[j, 1] * wij
            sv2 += comp(v, j, 2, d) * wij
    return sw, sp, sT, sdist, sv0, sv1, sv2, sc


@njit(inline="always", cache=True)
def walls_item(k, items, P, L, M, O):
    """Stage walls at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    p, v, T, rho, V, phase = P.p, P.v, P.T, P.rho, P.V, P.phase
    d = value(M.dim)
    i = items[k]
    pi, v0, v1, v2, Ti, rhoi, Vi, ph = walls_at(i, P, L, M)
    if value(M.biphase):
        phase[i] = ph
    p[i] = pi
    T[i] = Ti
    rho[i] = rhoi
    V[i] = Vi
    v[i, 0] = v0
    v[i, 1] = v1
    if d > 2:
        v[i, 2] = v2


walls = Loop(walls_item)
