"""Diagnostics of the heated cavity (docs/model.md §1) and generic flow measures.

- Nu-bar, the whole-cavity Nusselt number: volume average over fluid particles of the
  horizontal heat flux (u (T - T0) / alpha - dT/dx) in units of alpha dT / L, with dT/dx
  from a kernel-gradient-corrected SPH gradient (walls carry their extrapolated T).
- Nu(y) on the hot and cold walls from a kernel-weighted least-squares fit of T across the
  first particle layers, T = T0 + a s + b s^2 + (c + e s) (y - y_k) [+ (c' + e' s)(z - z_k)],
  s the distance from the wall, so Nu = -dT/dx at the wall without differencing the wall and
  its neighbour.  T0 is fitted, not pinned to the wall value: a small temperature slip next to
  the dummy particles (5e-5 in steady conduction at dx = 1/50) would otherwise read as a 0.5%
  error in the gradient.
- u_max on x = 0.5 and v_max on y = 0.5 (mid-plane z = 0.5 in 3D), interpolated with a
  Shepard-normalised kernel sum at the line, in alpha/L units, with their positions.
"""
import math

import numpy as np
from numba import njit, prange

from .kernels import Kernel
from .kernels import f as kf
from .particles import FLUID
from mpsph.decomposition import comm as mpi


@njit(cache=True)
def _solve(M, b):
    """Gaussian elimination with partial pivoting for the small (d x d) correction systems."""
    n = b.shape[0]
    A = M.copy()
    x = b.copy()
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[piv, c]):
                piv = r
        if A[piv, c] == 0.0:
            return b  # singular: fall back to the uncorrected gradient
        if piv != c:
            for k in range(n):
                A[c, k], A[piv, k] = A[piv, k], A[c, k]
            x[c], x[piv] = x[piv], x[c]
        for r in range(c + 1, n):
            fct = A[r, c] / A[c, c]
            for k in range(c, n):
                A[r, k] -= fct * A[c, k]
            x[r] -= fct * x[c]
    for c in range(n - 1, -1, -1):
        s = x[c]
        for k in range(c + 1, n):
            s -= A[c, k] * x[k]
        x[c] = s / A[c, c]
    return x


@njit(parallel=True, cache=True)
def corrected_gradient(x, phi, V, kind, start, nbr, items, kid, h, s, r2max):
    """grad phi_i = L_i sum_j V_j (phi_j - phi_i) grad W_ij with L_i = (sum_j V_j (x_j - x_i) (x) grad W_ij)^-1."""
    d = x.shape[1]
    out = np.zeros((x.shape[0], d))
    for k_item in prange(items.shape[0]):
        i = items[k_item]
        if kind[i] != FLUID:
            continue
        M = np.zeros((d, d))
        g = np.zeros(d)
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            rr = 0.0
            for a in range(d):
                t = x[i, a] - x[j, a]
                rr += t * t
            if rr >= r2max:
                continue
            fij = kf(kid, np.sqrt(rr) / h, s, h)
            for a in range(d):
                ga = fij * (x[i, a] - x[j, a]) * V[j]
                g[a] += (phi[j] - phi[i]) * ga
                for b in range(d):
                    M[b, a] += (x[j, b] - x[i, b]) * ga
        out[i] = _solve(M, g)
    return out


def _fluid_near(sim, select):
    """Fluid particles of every rank for which select(x) holds, sorted by global id (the same
    arrays on every rank): x, v, T, V."""
    p, f = sim.p, sim.fluid
    x = p.x[f]
    m = select(x)
    _, x, v, T, V = mpi.allgather_rows(sim.comm, p.gid[f][m], x[m], p.v[f][m], p.T[f][m], p.V[f][m])
    return x, v, T, V


def nusselt_mean(sim):
    c, p, nl = sim.case, sim.p, sim.nl
    grad = corrected_gradient(p.x, p.T, p.V, p.kind, nl.start, nl.nbr, sim.fluid, c.kernel_id, c.h,
                              sim.sigma, sim.r2max)
    f = sim.fluid
    flux = p.v[f, 0] * (p.T[f] - c.T_ref) / c.alpha - grad[f, 0]
    # summed exactly: Nu-bar drives the steady-state stop, which must not depend on the rank count
    sums = mpi.exact_sum(sim.comm, np.column_stack([p.V[f] * flux, p.V[f]]))
    return float(sums[0] / sums[1]) * c.size[0] / _delta_T(c)


def _delta_T(c):
    return abs(float(c.face("x_lo").temperature) - float(c.face("x_hi").temperature))


def wall_nusselt(sim, side):
    """Local Nu at the wall points (midpoints of a dx-spaced grid on the wall), their average,
    and Nu(y): the local values averaged over z in 3D, with the y of each row."""
    c = sim.case
    d, dx = c.dim, c.dx
    radius = c.support
    if side == "hot":
        x, _, T, _ = _fluid_near(sim, lambda x: x[:, 0] < radius)
        s = x[:, 0] - 0.0
        Tw = float(c.face("x_lo").temperature)
    else:
        x, _, T, _ = _fluid_near(sim, lambda x: c.size[0] - x[:, 0] < radius)
        s = c.size[0] - x[:, 0]
        Tw = float(c.face("x_hi").temperature)
    s, xt, Tt = s, x, T - Tw
    kern = Kernel(c.model.numerics.kernel, d, c.h)
    tang = list(range(1, d))
    ns = [int(round(c.size[a] / dx)) for a in tang]
    grids = np.meshgrid(*[(np.arange(n) + 0.5) * dx for n in ns], indexing="ij")
    targets = np.stack([g.ravel() for g in grids], axis=1)
    nu = np.empty(len(targets))
    sign = -1.0 if side == "hot" else 1.0
    sgn_dt = 1.0 if float(c.face("x_lo").temperature) >= float(c.face("x_hi").temperature) else -1.0
    for k, yk in enumerate(targets):
        dy = xt[:, tang] - yk
        r = np.sqrt(s**2 + np.sum(dy**2, axis=1))
        sel = r < radius
        wgt = np.sqrt(kern.w(r[sel]))
        ss = s[sel]
        A = np.column_stack([ss, ss * ss] + [ss * dy[sel, q] for q in range(d - 1)]
                            + [np.ones_like(ss)] + [dy[sel, q] for q in range(d - 1)])
        coef = np.linalg.lstsq(A * wgt[:, None], Tt[sel] * wgt, rcond=None)[0]
        nu[k] = sign * sgn_dt * coef[0] * c.size[0] / _delta_T(c)
    rows = nu.reshape(ns[0], -1).mean(axis=1)
    y = (np.arange(ns[0]) + 0.5) * dx
    return nu, float(np.mean(nu)), np.stack([y, rows], axis=1)


def line_profile(sim, axis_along, comp, n=201):
    """Shepard-interpolated velocity component `comp` along the line through the cavity centre
    parallel to axis `axis_along`; returns (coordinates, values)."""
    c = sim.case
    d = c.dim
    kern = Kernel(c.model.numerics.kernel, d, c.h)
    centre = 0.5 * np.asarray(c.size)
    others = [a for a in range(d) if a != axis_along]
    xn, v, _, Vn = _fluid_near(sim, lambda x: np.all(np.abs(x[:, others] - centre[others]) < c.support, axis=1))
    vn = v[:, comp]
    L = c.size[axis_along]
    coords = np.linspace(0.0, L, n)
    vals = np.empty(n)
    for k, q in enumerate(coords):
        pt = centre.copy()
        pt[axis_along] = q
        wk = kern.w(np.linalg.norm(xn - pt, axis=1)) * Vn
        sw = wk.sum()
        vals[k] = float(wk @ vn / sw) if sw > 0 else 0.0
    return coords, vals


def _peak(coords, vals):
    k = int(np.argmax(vals))
    if 0 < k < len(vals) - 1:
        y0, y1, y2 = vals[k - 1], vals[k], vals[k + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            off = 0.5 * (y0 - y2) / den
            dxs = coords[1] - coords[0]
            return y1 - 0.25 * (y0 - y2) * off, coords[k] + off * dxs
    return vals[k], coords[k]


def cavity(sim):
    """Nusselt numbers and midline velocity maxima of the heated cavity.  Reads the particles as
    they are: their ghosts and wall fields must be current for the state held (sim.refresh)."""
    c = sim.case
    out = {"nu_mean": nusselt_mean(sim)}
    local, out["nu_hot"], out["nu_hot_y"] = wall_nusselt(sim, "hot")
    if c.dim == 3:   # the hot wall's Nu along the symmetry plane z = size_z / 2, mean over y
        cols = local.reshape(len(out["nu_hot_y"]), -1)
        nz = cols.shape[1]
        out["nu_hot_mid"] = float(np.mean(cols[:, (nz - 1) // 2:nz // 2 + 1]))
    _, out["nu_cold"], out["nu_cold_y"] = wall_nusselt(sim, "cold")
    unit = c.alpha / c.size[0]
    y, u = line_profile(sim, 1, 0)
    umax, yu = _peak(y, u)
    x, v = line_profile(sim, 0, 1)
    vmax, xv = _peak(x, v)
    out.update(u_max=umax / unit, u_max_y=yu, v_max=vmax / unit, v_max_x=xv)
    return out


def kinetic_energy(sim):
    """Summed exactly (the steady-state stop may act on it)."""
    p, f = sim.p, sim.fluid
    return 0.5 * mpi.exact_sum(sim.comm, p.m[f] * np.einsum("ij,ij->i", p.v[f], p.v[f]))


def max_speed(sim):
    p, f = sim.p, sim.fluid
    return math.sqrt(mpi.allmax(sim.comm, float(np.max(np.einsum("ij,ij->i", p.v[f], p.v[f]), initial=0.0))))
