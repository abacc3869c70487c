"""Measures of convection: the heated cavity (docs/model.md §1) and the layer heated from below.

- Nu-bar, the whole-cavity Nusselt number: volume average over fluid particles of the
  horizontal heat flux (u (T - T0) / alpha - dT/dx) in units of alpha dT / L, with dT/dx
  from a kernel-gradient-corrected SPH gradient (walls carry their extrapolated T).
- The layer heated from below (Rayleigh-Benard) the same way along y: Nu-bar of the vertical heat
  flux, each plate's Nu(x) from the fit below, and the rolls counted on the mid-height line.
- The heat each face passes to the fluid as the scheme passes it: the energy equation's pair terms
  between fluid particles and the wall particles behind that face (wall_heat), in the units of
  Nu.  The fluid-fluid terms cancel pair by pair, so the faces' sum is the fluid's heat gain per
  unit time: zero, to rounding, in a steady state.  Nu of the hot and cold walls measured so is
  what the scheme conserves; the fit below estimates the same from the temperature field.
- Nu(y) on the hot and cold walls from a kernel-weighted least-squares fit of T across the
  first particle layers, T = T0 + a s + b s^2 + (c + e s) (y - y_k) [+ (c' + e' s)(z - z_k)],
  s the distance from the wall, so Nu = -dT/dx at the wall without differencing the wall and
  its neighbour.  T0 is fitted, not pinned to the wall value: a small temperature slip next to
  the dummy particles (5e-5 in steady conduction at dx = 1/50) would otherwise read as a 0.5%
  error in the gradient.
- u_max on x = 0.5 and v_max on y = 0.5 (mid-plane z = 0.5 in 3D), interpolated with a
  Shepard-normalised kernel sum at the line, in alpha/L units, with their positions, and the
  profiles they are the peaks of: u(y) at x = 1/2, v(x) and T(x) at y = 1/2.
"""

import numpy as np
from numba import njit, prange

from mpsph.core.faces import face_index, symmetry_faces
from mpsph.core.pairs import pairs
from mpsph.core.particles import FLUID
from mpsph.decomposition import comm as mpi
from mpsph.measures import flow
from mpsph.sph.kernels import Kernel, gradient_factors
from mpsph.sph.kernels import f as kf
from mpsph.sph.model import EPS2_OVER_H2
from mpsph.sph.vectors import separation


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
    """grad phi_i = L_i sum_j V_j (phi_j - phi_i) grad W_ij with L_i = (sum_j V_j (x_j - x_i) (x) grad
    W_ij)^-1."""
    d = x.shape[1]
    out = np.zeros((x.shape[0], d))
    for k_item in prange(items.shape[0]):
        i = items[k_item]
        if kind[i] != FLUID:
            continue
        M = np.zeros((d, d))
        g = np.zeros(d)
        xi2 = x[i, 2] if d > 2 else 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            d0, d1, d2, rr = separation(x, x[i, 0], x[i, 1], xi2, j, d)
            if rr >= r2max:
                continue
            fij = kf(kid, np.sqrt(rr) / h, s, h)
            xij = (d0, d1, d2)
            for a in range(d):
                ga = fij * xij[a] * V[j]
                g[a] += (phi[j] - phi[i]) * ga
                for b in range(d):
                    M[b, a] -= xij[b] * ga
        out[i] = _solve(M, g)
    return out


@njit(parallel=True, cache=True)
def wall_heat_sums(x, T, V, kind, face, start, nbr, items, kernel, n_faces):
    """Per fluid particle of `items`, the conduction term of the energy equation (mpsph.sph.rates)
    over its wall neighbours, one column per face they lie behind (`face`):
    sum_j (T_i - T_j)(V_i^2 + V_j^2) fs_ij, the heat the walls pass to particle i per unit time
    and unit conductivity.  `kernel`: (kernel id, h, its normalisation, the support squared)."""
    d = x.shape[1]
    kid, h, s, r2max = kernel
    hinv = 1.0 / h
    eps2 = EPS2_OVER_H2 * h * h
    out = np.zeros((items.shape[0], n_faces))
    for k_item in prange(items.shape[0]):
        i = items[k_item]
        xi2 = x[i, 2] if d > 2 else 0.0
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if kind[j] == FLUID:
                continue
            _, _, _, rr = separation(x, x[i, 0], x[i, 1], xi2, j, d)
            if rr >= r2max:
                continue
            _, fs = gradient_factors(kid, rr, hinv, s, eps2)
            out[k_item, face[j]] += (T[i] - T[j]) * (V[i] * V[i] + V[j] * V[j]) * fs
    return out


def wall_heat(sim, axis):
    """The heat each face (x_lo, x_hi, y_lo, ...) passes to the fluid per unit time, summed exactly
    over ranks, in units of kappa dT A / L for the faces across `axis` (dT their temperature
    difference, L the box along it, A their area): the hot face's value is its Nusselt number,
    the cold face's minus its own, and their sum with the others' the fluid's heat gain."""
    c, p, nl = sim.case, sim.p, sim.nl
    walls = p.kind != FLUID
    face = np.zeros(len(p.kind), dtype=np.int64)
    face[walls] = face_index(c.size, c.periodic, p.x[walls], symmetry_faces(c))
    sums = wall_heat_sums(p.x, p.T, p.V, p.kind, face, nl.start, nl.nbr, sim.fluid,
                          (c.kernel_id, c.h, c.sigma_grad, sim.r2max), 2 * c.dim)
    area = float(np.prod([c.size[b] for b in range(c.dim) if b != axis]))
    return mpi.exact_sum(sim.comm, sums) * c.size[axis] / (_delta_T(c, axis) * area)


def heat_balance(sim, axis):
    """{nu_hot_q, nu_cold_q, heat_imbalance} across `axis` (wall_heat): the Nusselt numbers of the
    hot and cold faces as the scheme passes their heat, and the fluid's net heat gain over the
    hot face's input."""
    q = wall_heat(sim, axis)
    n = "xyz"[axis]
    lo, hi = (float(sim.case.face(f"{n}_{s}").temperature) for s in ("lo", "hi"))
    hot, cold = (2 * axis, 2 * axis + 1) if lo >= hi else (2 * axis + 1, 2 * axis)
    return {"nu_hot_q": float(q[hot]), "nu_cold_q": float(-q[cold]),
            "heat_imbalance": float(q.sum() / q[hot])}


def _fluid_near(sim, select):
    """Fluid particles of every rank for which select(x) holds, sorted by global id (the same
    arrays on every rank): x, v, T, V."""
    p, f = sim.p, sim.fluid
    x = p.x[f]
    m = select(x)
    _, x, v, T, V = mpi.allgather_rows(sim.comm, p.gid[f][m], x[m], p.v[f][m], p.T[f][m], p.V[f][m])
    return x, v, T, V


def nusselt_mean(sim, axis=0):
    """The volume average of the heat flux along `axis` (u_a (T - T0)/alpha - dT/dx_a) over the
    fluid, in units of alpha dT / L with L the box along that axis and dT its faces' difference."""
    c, p, nl = sim.case, sim.p, sim.nl
    grad = corrected_gradient(p.x, p.T, p.V, p.kind, nl.start, nl.nbr, sim.fluid, c.kernel_id, c.h,
                              c.sigma_grad, sim.r2max)
    f = sim.fluid
    flux = p.v[f, axis] * (p.T[f] - c.T_ref) / c.alpha - grad[f, axis]
    # summed exactly: Nu-bar drives the steady-state stop, which must not depend on the rank count
    sums = mpi.exact_sum(sim.comm, np.column_stack([p.V[f] * flux, p.V[f]]))
    return float(sums[0] / sums[1]) * c.size[axis] / _delta_T(c, axis)


def _delta_T(c, axis):
    n = "xyz"[axis]
    return abs(float(c.face(f"{n}_lo").temperature) - float(c.face(f"{n}_hi").temperature))


def wall_nusselt(sim, face):
    """Local Nu at the points of a dx-spaced grid on `face` (a wall at a fixed temperature: x_lo,
    x_hi, y_lo or y_hi), their average, and the profile along the face's first tangential axis
    (the local values averaged over the other in 3D), with that axis' coordinate of each row.
    Each point's fit takes the fluid particles within a kernel support of it (pairs from a k-d
    tree, periodic along periodic faces), weighted by W, and is solved with the others at once."""
    c = sim.case
    d, dx, radius = c.dim, c.dx, c.support
    a, hi = "xyz".index(face[0]), face.endswith("_hi")
    L = c.size[a]
    x, _, T, _ = _fluid_near(sim, (lambda x: L - x[:, a] < radius) if hi else (lambda x: x[:, a] < radius))
    s = (L - x[:, a] if hi else x[:, a]) / dx          # distance from the wall, in dx (the fit's scale)
    Tt = T - float(c.face(face).temperature)
    tang = [b for b in range(d) if b != a]
    ns = [int(round(c.size[b] / dx)) for b in tang]
    grids = np.meshgrid(*[(np.arange(n) + 0.5) * dx for n in ns], indexing="ij")
    targets = np.stack([g.ravel() for g in grids], axis=1)
    k, j, dy = pairs(targets, x[:, tang], [c.size[b] for b in tang], [c.periodic[b] for b in tang], radius)
    dy /= dx
    sj = s[j]
    r = np.sqrt(sj**2 + np.sum(dy**2, axis=1)) * dx
    keep = r < radius
    k, sj, dy, Tj = k[keep], sj[keep], dy[keep], Tt[j[keep]]
    w = Kernel(c.model.numerics.kernel, d, c.h).w(r[keep])
    # T - T_wall = T0 + a s + b s^2 + (c + e s) . dy: a, the wall-normal gradient, is coefficient 0
    A = np.column_stack([sj, sj * sj, *(sj * dy[:, q] for q in range(d - 1)), np.ones_like(sj),
                         *(dy[:, q] for q in range(d - 1))])
    n_t, n_c = len(targets), A.shape[1]
    M = np.empty((n_t, n_c, n_c))
    for p_ in range(n_c):
        for q in range(p_, n_c):
            M[:, p_, q] = M[:, q, p_] = np.bincount(k, weights=w * A[:, p_] * A[:, q], minlength=n_t)
    rhs = np.stack([np.bincount(k, weights=w * A[:, q] * Tj, minlength=n_t) for q in range(n_c)], axis=1)
    grad = np.linalg.solve(M, rhs[..., None])[:, 0, 0] / dx
    other = "xyz"[a] + ("_lo" if hi else "_hi")
    hotter = float(c.face(face).temperature) >= float(c.face(other).temperature)
    nu = (-grad if hotter else grad) * L / _delta_T(c, a)
    rows = nu.reshape(ns[0], -1).mean(axis=1)
    coord = (np.arange(ns[0]) + 0.5) * dx
    return nu, float(np.mean(nu)), np.stack([coord, rows], axis=1)




def line_profile(sim, axis_along, comp, n=201):
    """Shepard-interpolated velocity component `comp` (or the temperature, comp "T") along the line
    through the cavity centre parallel to axis `axis_along`; returns (coordinates, values)."""
    c = sim.case
    d = c.dim
    kern = Kernel(c.model.numerics.kernel, d, c.h)
    centre = 0.5 * np.asarray(c.size)
    others = [a for a in range(d) if a != axis_along]
    xn, v, T, Vn = _fluid_near(
        sim, lambda x: np.all(np.abs(x[:, others] - centre[others]) < c.support, axis=1)
    )
    vn = T if comp == "T" else v[:, comp]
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
    out = {"nu_mean": nusselt_mean(sim, 0)}
    local, out["nu_hot"], out["nu_hot_y"] = wall_nusselt(sim, "x_lo")
    if c.dim == 3:   # the hot wall's Nu along the symmetry plane z = size_z / 2, mean over y
        cols = local.reshape(len(out["nu_hot_y"]), -1)
        nz = cols.shape[1]
        out["nu_hot_mid"] = float(np.mean(cols[:, (nz - 1) // 2:nz // 2 + 1]))
    _, out["nu_cold"], out["nu_cold_y"] = wall_nusselt(sim, "x_hi")
    out.update(heat_balance(sim, 0))
    unit = c.alpha / c.size[0]
    y, u = line_profile(sim, 1, 0)
    umax, yu = _peak(y, u)
    x, v = line_profile(sim, 0, 1)
    vmax, xv = _peak(x, v)
    _, T = line_profile(sim, 0, "T")
    out.update(u_max=umax / unit, u_max_y=yu, v_max=vmax / unit, v_max_x=xv,
               profiles={"y": y, "u": u / unit, "x": x, "v": v / unit, "T": T})
    return out


def benard(sim):
    """The layer heated from below: Nu of the vertical heat flux (volume average; each plate's
    fit, with Nu(x)), the kinetic energy, the mean density and the rolls on the mid-height line."""
    out = {"nu_mean": nusselt_mean(sim, 1)}
    _, out["nu_hot"], out["nu_hot_x"] = wall_nusselt(sim, "y_lo")
    _, out["nu_cold"], out["nu_cold_x"] = wall_nusselt(sim, "y_hi")
    out.update(heat_balance(sim, 1))
    out["kinetic_energy"] = flow.kinetic_energy(sim)
    out["rho_mean"] = flow.mean_density(sim)
    _, v = line_profile(sim, 0, 1)
    out["rolls"] = count_rolls(v, sim.case.periodic[0])
    return out




def count_rolls(v, periodic, floor=0.01):
    """Rolls along a line from the sign changes of the vertical velocity v sampled on it (both
    ends included), ignoring samples under `floor` times the largest |v|: across a periodic box
    each change bounds a roll (the wrap counted once), between walls the rolls are one more."""
    vmax = float(np.max(np.abs(v), initial=0.0))
    if vmax == 0.0:
        return 0
    sig = np.sign(v[np.abs(v) > floor * vmax])
    if periodic:
        sig = np.append(sig, sig[0])
    changes = int(np.count_nonzero(sig[1:] != sig[:-1]))
    return changes if periodic else changes + 1
