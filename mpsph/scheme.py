"""The pair interactions of the model (paper eqs 1-5, 11; DESIGN §4) as numba stages.

Stage A  number density: V_i = 1 / sum_j W_ij and the EOS (eq. 4) for fluid.
Stage B  walls (Adami et al. 2012): pressure extrapolated with the body force,
         no-slip velocity and temperature extrapolated linearly through the
         wall surface, from the fluid around each dummy particle.
Stage D  rates: continuity (eq. 1), momentum (eq. 3) with the Hu & Adams volume
         factor V_i^2 + V_j^2 and the background pressure P0, energy (eq. 5),
         body force and Boussinesq buoyancy (eq. 11).

Each stage is one module-level function (cached by numba) that loops, in parallel, over
`items`: the indices of the particles it updates (fluid or walls), so threads share the work
evenly whatever the storage order.  The flags
`do_flow` / `do_energy` select the terms a case needs.  Sums over j run in the
neighbour list's canonical order and never use fastmath, so they are
bitwise reproducible on any rank count.  One definition serves 2D and 3D:
vectors are carried as three scalars, the third zero in 2D (no per-particle
allocation in the pair loops).
"""
import numpy as np
from numba import njit, prange

from .kernels import dwdq
from .kernels import w as kw
from .particles import FLUID, T_DIRICHLET

VISC_HU_ADAMS = 0
VISC_PAPER = 1
VISCOSITY_FORMS = {"hu-adams": VISC_HU_ADAMS, "paper": VISC_PAPER}


@njit(inline="always", cache=True)
def comp(a, i, k):
    """Component k of row i of an (n, d) array, 0 beyond d: 2D and 3D share one pair loop."""
    return a[i, k] if k < a.shape[1] else 0.0


@njit(inline="always", cache=True)
def separation(x, xi0, xi1, xi2, j):
    """x_i - x_j as three components (the third 0 in 2D) and its square length."""
    d0 = xi0 - x[j, 0]
    d1 = xi1 - x[j, 1]
    d2 = xi2 - comp(x, j, 2)
    return d0, d1, d2, d0 * d0 + d1 * d1 + d2 * d2


@njit(inline="always", cache=True)
def eos(rho, rho0, P0):
    """Eq. (4) with the 0.98 clamp on the density ratio."""
    r = rho / rho0
    if r < 0.98:
        r = 0.98
    r2 = r * r
    return P0 * (r2 * r2 * r2 * r - 1.0)


@njit(inline="always", cache=True)
def eos_inverse(p, rho0, P0):
    r = p / P0 + 1.0
    if r < 0.98 ** 7:
        r = 0.98 ** 7
    return rho0 * r ** (1.0 / 7.0)


@njit(parallel=True, cache=True)
def number_density(x, kind, rho, m, start, nbr, items, kid, h, s, r2max, rho0, P0, summation, V, p):
    """Stage A: V_i = 1/sum_j W_ij over all neighbours (self included) and p_i from the EOS, fluid only;
    with `summation` the density is m_i / V_i instead of the integrated continuity equation."""
    w0 = kw(kid, 0.0, s)
    hinv = 1.0 / h
    for k_item in prange(items.shape[0]):
        i = items[k_item]
        if kind[i] != FLUID:
            continue
        xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2)
        acc = w0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j)
            if rr < r2max:
                acc += kw(kid, np.sqrt(rr) * hinv, s)
        V[i] = 1.0 / acc
        if summation:
            rho[i] = m[i] * acc
        p[i] = eos(rho[i], rho0, P0)


@njit(parallel=True, cache=True)
def walls(x, v, vw, wn, wd, kind, tbc, Tw, T, rho, p, V, m, start, nbr, items, kid, h, s, r2max,
          gravity, buoyancy, T_ref, rho0, P0, ratio_cap, do_flow, do_energy):
    """Stage B: fields of the dummy wall particles from the fluid around them.

    Pressure (Adami 2012): p_w = sum_f (p_f + rho_f b_f . (x_w - x_f)) W / sum_f W, with b_f the
    body acceleration of fluid particle f.  Velocity and a Dirichlet temperature are extrapolated
    linearly through the wall surface: phi_w = phi_wall - (d_w / d_f)(phi_f - phi_wall), with
    d_f the kernel-weighted mean distance of the fluid in front of the wall and the ratio
    capped (Morris et al. 1997); an adiabatic wall copies the fluid temperature.
    """
    d = x.shape[1]
    hinv = 1.0 / h
    g0, g1, g2 = gravity[0], gravity[1], (gravity[2] if d > 2 else 0.0)
    b0, b1, b2 = buoyancy[0], buoyancy[1], (buoyancy[2] if d > 2 else 0.0)
    for k_item in prange(items.shape[0]):
        i = items[k_item]
        if kind[i] == FLUID:
            continue
        xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2)
        n0, n1, n2 = wn[i, 0], wn[i, 1], comp(wn, i, 2)
        sw = 0.0
        sp = 0.0
        sT = 0.0
        sdist = 0.0
        sv0 = 0.0
        sv1 = 0.0
        sv2 = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if kind[j] != FLUID:
                continue
            d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j)
            if rr >= r2max:
                continue
            wij = kw(kid, np.sqrt(rr) * hinv, s)
            sw += wij
            sdist += (-(d0 * n0 + d1 * n1 + d2 * n2) - wd[i]) * wij
            sT += T[j] * wij
            if do_flow:
                dT = T[j] - T_ref
                bdot = (g0 + b0 * dT) * d0 + (g1 + b1 * dT) * d1 + (g2 + b2 * dT) * d2
                sp += (p[j] + rho[j] * bdot) * wij
                sv0 += v[j, 0] * wij
                sv1 += v[j, 1] * wij
                sv2 += comp(v, j, 2) * wij
        if sw > 0.0:
            ratio = wd[i] / max(sdist / sw, 1e-12 * h)
            if ratio > ratio_cap:
                ratio = ratio_cap
            if do_flow:
                p[i] = sp / sw
                v[i, 0] = vw[i, 0] - ratio * (sv0 / sw - vw[i, 0])
                v[i, 1] = vw[i, 1] - ratio * (sv1 / sw - vw[i, 1])
                if d > 2:
                    v[i, 2] = vw[i, 2] - ratio * (sv2 / sw - vw[i, 2])
            if do_energy:
                if tbc[i] == T_DIRICHLET:
                    T[i] = Tw[i] - ratio * (sT / sw - Tw[i])
                else:
                    T[i] = sT / sw
        else:
            p[i] = 0.0
            for a in range(d):
                v[i, a] = vw[i, a]
            if do_energy:
                T[i] = Tw[i] if tbc[i] == T_DIRICHLET else T_ref
        rho[i] = eos_inverse(p[i], rho0, P0) if do_flow else rho0
        V[i] = m[i] / rho[i]


@njit(parallel=True, cache=True)
def rates(x, v, vw, kind, rho, p, T, V, m, start, nbr, items, kid, h, s, r2max,
          pb, mu, kappa, cp, gravity, buoyancy, T_ref, visc_form, do_flow, do_energy, drho, dv, dT, dshift):
    """Stage D: d(rho)/dt (eq. 1), dv/dt (eq. 3) and dT/dt (eq. 5) of every owned fluid particle,
    and dshift = -(1/m_i) sum_j (V_i^2 + V_j^2) grad W, the transport acceleration per unit
    background pressure.  `pb` is the background pressure acting in the momentum equation.

    visc_form VISC_HU_ADAMS: mu (V_i^2 + V_j^2) (v_i - v_j) (1/r) dW/dr (Hu & Adams 2006, Morris 1997);
    VISC_PAPER: eq. (3)'s (2 + d) mu (r_ij . v_ij) / (r^2 + eps^2) (V_i^2 + V_j^2) grad W, whose fourth
    lattice moment is anisotropic at h = 4dx/3 (Poiseuille flow 3.9% off at dx = 1/30, against 0.3%).
    """
    d = x.shape[1]
    eps2 = 1e-4 * h * h                 # (0.01 h)^2
    hinv = 1.0 / h
    paper = visc_form == VISC_PAPER
    visc = (2.0 + d) * mu if paper else mu
    for k_item in prange(items.shape[0]):
        i = items[k_item]
        if kind[i] != FLUID:
            continue
        xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2)
        vi0, vi1, vi2 = v[i, 0], v[i, 1], comp(v, i, 2)
        Vi2 = V[i] * V[i]
        pi, rhoi, Ti = p[i], rho[i], T[i]
        acc_rho = 0.0
        acc_T = 0.0
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j)
            if rr >= r2max:
                continue
            r = np.sqrt(rr)
            g = dwdq(kid, r * hinv, s)
            inv = hinv / (r * (rr + eps2))        # one division serves both factors below
            fij = g * (rr + eps2) * inv            # (1/r) dW/dr: grad_i W_ij = fij * (x_i - x_j)
            fs = g * rr * inv                      # fij * r^2 / (r^2 + eps^2)
            vt = Vi2 + V[j] * V[j]
            if do_flow:
                u0 = vi0 - v[j, 0]
                u1 = vi1 - v[j, 1]
                u2 = vi2 - comp(v, j, 2)
                if kind[j] != FLUID:             # continuity sees the wall at its own velocity
                    c0 = vi0 - vw[j, 0]
                    c1 = vi1 - vw[j, 1]
                    c2 = vi2 - comp(vw, j, 2)
                else:
                    c0, c1, c2 = u0, u1, u2
                acc_rho += V[j] * (c0 * d0 + c1 * d1 + c2 * d2) * fij
                pt = (pi * rho[j] + p[j] * rhoi) / (rhoi + rho[j])
                vf = vt * fij
                if paper:
                    coef = (-(pt + pb) + visc * (d0 * u0 + d1 * u1 + d2 * u2) / (rr + eps2)) * vf
                    cvel = 0.0
                else:
                    coef = -(pt + pb) * vf
                    cvel = visc * vt * fs
                a0 += coef * d0 + cvel * u0
                a1 += coef * d1 + cvel * u1
                a2 += coef * d2 + cvel * u2
                s0 += vf * d0
                s1 += vf * d1
                s2 += vf * d2
            if do_energy:
                acc_T += (Ti - T[j]) * vt * fs
        if do_flow:
            drho[i] = rhoi * acc_rho
            mi = m[i]
            dTb = Ti - T_ref
            dv[i, 0] = a0 / mi + gravity[0] + buoyancy[0] * dTb
            dv[i, 1] = a1 / mi + gravity[1] + buoyancy[1] * dTb
            dshift[i, 0] = -s0 / mi
            dshift[i, 1] = -s1 / mi
            if d > 2:
                dv[i, 2] = a2 / mi + gravity[2] + buoyancy[2] * dTb
                dshift[i, 2] = -s2 / mi
        if do_energy:
            # one phase: the harmonic mean of equal conductivities is the conductivity itself
            dT[i] = kappa * acc_T / (m[i] * cp)
