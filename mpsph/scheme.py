"""The pair interactions of the model (paper eqs 1-5, 11; DESIGN §4) as numba stages.

Stage A  number density: V_i = 1 / sum_j W_ij and the EOS (eq. 4) for fluid.
Stage B  walls (Adami et al. 2012): pressure extrapolated with the body force,
         no-slip velocity and temperature extrapolated linearly through the
         wall surface, from the fluid around each dummy particle.
Stage D  rates: continuity (eq. 1), momentum (eq. 3) with the Hu & Adams volume
         factor V_i^2 + V_j^2 and the background pressure P0, energy (eq. 5),
         body force and Boussinesq buoyancy (eq. 11).

Each stage is one module-level function (cached by numba); the flags
`do_flow` / `do_energy` select the terms a case needs.  Sums over j run in the
neighbour list's canonical order and never use fastmath, so they are
bitwise reproducible on any rank count.
"""
import numpy as np
from numba import njit, prange

from .kernels import f as kf
from .kernels import w as kw
from .particles import FLUID, T_DIRICHLET

VISC_HU_ADAMS = 0
VISC_PAPER = 1
VISCOSITY_FORMS = {"hu-adams": VISC_HU_ADAMS, "paper": VISC_PAPER}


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
def number_density(x, kind, rho, m, start, nbr, n_own, kid, h, s, r2max, rho0, P0, summation, V, p):
    """Stage A: V_i = 1/sum_j W_ij over all neighbours (self included) and p_i from the EOS, fluid only;
    with `summation` the density is m_i / V_i instead of the integrated continuity equation."""
    d = x.shape[1]
    w0 = kw(kid, 0.0, s)
    for i in prange(n_own):
        if kind[i] != FLUID:
            continue
        acc = w0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            rr = 0.0
            for a in range(d):
                t = x[i, a] - x[j, a]
                rr += t * t
            if rr < r2max:
                acc += kw(kid, np.sqrt(rr) / h, s)
        V[i] = 1.0 / acc
        if summation:
            rho[i] = m[i] * acc
        p[i] = eos(rho[i], rho0, P0)


@njit(parallel=True, cache=True)
def walls(x, v, vw, wn, wd, kind, tbc, Tw, T, rho, p, V, m, start, nbr, n_own, kid, h, s, r2max,
          gravity, buoyancy, T_ref, rho0, P0, ratio_cap, do_flow, do_energy):
    """Stage B: fields of the dummy wall particles from the fluid around them.

    Pressure (Adami 2012): p_w = sum_f (p_f + rho_f b_f . (x_w - x_f)) W / sum_f W, with b_f the
    body acceleration of fluid particle f.  Velocity and a Dirichlet temperature are extrapolated
    linearly through the wall surface: phi_w = phi_wall - (d_w / d_f)(phi_f - phi_wall), with
    d_f the kernel-weighted mean distance of the fluid in front of the wall and the ratio
    capped (Morris et al. 1997); an adiabatic wall copies the fluid temperature.
    """
    d = x.shape[1]
    for i in prange(n_own):
        if kind[i] == FLUID:
            continue
        sw = 0.0
        sp = 0.0
        sT = 0.0
        sdist = 0.0
        sv = np.zeros(d)
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if kind[j] != FLUID:
                continue
            rr = 0.0
            for a in range(d):
                t = x[i, a] - x[j, a]
                rr += t * t
            if rr >= r2max:
                continue
            wij = kw(kid, np.sqrt(rr) / h, s)
            sw += wij
            if do_flow:
                bdot = 0.0
                dn = 0.0
                for a in range(d):
                    ba = gravity[a] + buoyancy[a] * (T[j] - T_ref)
                    bdot += ba * (x[i, a] - x[j, a])
                    dn += (x[j, a] - x[i, a]) * wn[i, a]
                sp += (p[j] + rho[j] * bdot) * wij
                for a in range(d):
                    sv[a] += v[j, a] * wij
            else:
                dn = 0.0
                for a in range(d):
                    dn += (x[j, a] - x[i, a]) * wn[i, a]
            sdist += (dn - wd[i]) * wij
            sT += T[j] * wij
        if sw > 0.0:
            ratio = wd[i] / max(sdist / sw, 1e-12 * h)
            if ratio > ratio_cap:
                ratio = ratio_cap
            if do_flow:
                p[i] = sp / sw
                for a in range(d):
                    v[i, a] = vw[i, a] - ratio * (sv[a] / sw - vw[i, a])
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
def rates(x, v, vw, kind, rho, p, T, V, m, start, nbr, n_own, kid, h, s, r2max,
          pb, mu, kappa, cp, gravity, buoyancy, T_ref, visc_form, do_flow, do_energy, drho, dv, dT, dshift):
    """Stage D: d(rho)/dt (eq. 1), dv/dt (eq. 3) and dT/dt (eq. 5) of every owned fluid particle.

    visc_form VISC_HU_ADAMS: mu (V_i^2 + V_j^2) (v_i - v_j) (1/r) dW/dr (Hu & Adams 2006, Morris 1997);
    VISC_PAPER: eq. (3)'s (2 + d) mu (r_ij . v_ij) / (r^2 + eps^2) (V_i^2 + V_j^2) grad W, whose fourth
    lattice moment is anisotropic at h = 4dx/3 (Poiseuille flow 3.9% off at dx = 1/30, against 0.3%).
    """
    d = x.shape[1]
    eps2 = 1e-4 * h * h                 # (0.01 h)^2
    visc = (2.0 + d) * mu if visc_form == VISC_PAPER else mu
    for i in prange(n_own):
        if kind[i] != FLUID:
            continue
        Vi2 = V[i] * V[i]
        acc_rho = 0.0
        acc_T = 0.0
        acc = np.zeros(d)
        accb = np.zeros(d)
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            rr = 0.0
            for a in range(d):
                t = x[i, a] - x[j, a]
                rr += t * t
            if rr >= r2max:
                continue
            fij = kf(kid, np.sqrt(rr) / h, s, h)    # grad_i W_ij = fij * (x_i - x_j)
            vt = Vi2 + V[j] * V[j]
            if do_flow:
                wall = kind[j] != FLUID
                cont = 0.0                          # (v_i - v_j) . grad W, wall at its own velocity
                rv = 0.0                            # (x_i - x_j) . (v_i - v_j), wall no-slip velocity
                for a in range(d):
                    xa = x[i, a] - x[j, a]
                    vj_c = vw[j, a] if wall else v[j, a]
                    cont += (v[i, a] - vj_c) * xa
                    rv += (v[i, a] - v[j, a]) * xa
                acc_rho += V[j] * cont * fij
                pt = (p[i] * rho[j] + p[j] * rho[i]) / (rho[i] + rho[j])
                if visc_form == VISC_PAPER:
                    coef = (-(pt + pb) + visc * rv / (rr + eps2)) * vt * fij
                    cvel = 0.0
                else:
                    coef = -(pt + pb) * vt * fij
                    cvel = visc * vt * fij * rr / (rr + eps2)
                for a in range(d):
                    acc[a] += coef * (x[i, a] - x[j, a]) + cvel * (v[i, a] - v[j, a])
                    accb[a] += vt * fij * (x[i, a] - x[j, a])
            if do_energy:
                acc_T += (T[i] - T[j]) * vt * rr * fij / (rr + eps2)
        if do_flow:
            drho[i] = rho[i] * acc_rho
            for a in range(d):
                dv[i, a] = acc[a] / m[i] + gravity[a] + buoyancy[a] * (T[i] - T_ref)
                dshift[i, a] = -accb[a] / m[i]
        if do_energy:
            # harmonic mean of equal conductivities is the conductivity itself
            dT[i] = kappa * acc_T / (m[i] * cp)
