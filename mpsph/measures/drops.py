"""Diagnostics of the drop scenes (docs/model.md §9): the drop's centroid and velocity (mass-weighted
over its particles), its deformation, the pressure jump across the interface against Laplace's
and the largest velocity (the spurious currents of a drop at rest).  Sums over ranks are exact
(decomposition.comm.exact_sum): U* may drive the steady-state stop, and every figure is the
same on any rank count."""
import numpy as np

from mpsph.decomposition import comm as mpi

# the pressure jump is measured this many kernel supports (h units) away from the interface
AWAY = 3.0


def measure(sim):
    """{centroid, velocity, u_star, deformation, dp_measured, dp_laplace, v_spurious_max} of the
    drop; u_star = |v_drop| / U, U = 1 the velocity unit of drop scenes."""
    c, p, f = sim.case, sim.p, sim.fsel
    x, v, m, ph = p.x[f], p.v[f], p.m[f], p.phase[f]
    drop = ph == 1
    md, xd = m[drop], x[drop]
    mass = mpi.exact_sum(sim.comm, md)
    centre = mpi.exact_sum(sim.comm, md[:, None] * xd) / mass
    vel = mpi.exact_sum(sim.comm, md[:, None] * v[drop]) / mass
    rel = xd - centre
    second = mpi.exact_sum(sim.comm, (md[:, None] * rel)[:, :, None] * rel[:, None, :]) / mass
    # deformation (a_x - a_y) / (a_x + a_y) from the moments along x and y: signed, so that an
    # oscillation about the circle crosses zero every half period
    ax, ay = np.sqrt(second[0, 0]), np.sqrt(second[1, 1])
    r = np.sqrt(np.einsum("ij,ij->i", x - centre, x - centre))
    away = AWAY * c.h
    inside = drop & (r < c.radius - away)
    outside = ~drop & (r > c.radius + away)
    pf = p.p[f]
    sums = mpi.exact_sum(
        sim.comm, np.column_stack([np.where(inside, pf, 0.0), inside, np.where(outside, pf, 0.0), outside])
    )
    dp = sums[0] / sums[1] - sums[2] / sums[3] if sums[1] > 0 and sums[3] > 0 else float("nan")
    speed = float(np.sqrt(np.max(np.einsum("ij,ij->i", v, v), initial=0.0)))
    return {"centroid": centre.tolist(), "velocity": vel.tolist(), "u_star": float(np.linalg.norm(vel)),
            "deformation": float((ax - ay) / (ax + ay)), "dp_measured": float(dp), "dp_laplace": c.dp_laplace,
            "v_spurious_max": float(mpi.allmax(sim.comm, speed))}


def lamb_period(dim, sigma, radius, rho_d, rho_o, n=2):
    """Lamb's inviscid period of the n-mode of a drop of radius R in another fluid (docs/model.md §9):
    omega^2 = (n^3 - n) sigma / ((rho_d + rho_o) R^3) in 2D, and
    n (n - 1)(n + 1)(n + 2) sigma / (((n + 1) rho_d + n rho_o) R^3) in 3D."""
    if dim == 2:
        omega2 = (n**3 - n) * sigma / ((rho_d + rho_o) * radius**3)
    else:
        omega2 = n * (n - 1) * (n + 1) * (n + 2) * sigma / (((n + 1) * rho_d + n * rho_o) * radius**3)
    return 2.0 * np.pi / np.sqrt(omega2)


def zero_crossings(t, deformation):
    """The times at which the signed deformation crosses zero, interpolated linearly between checks."""
    t, D = np.asarray(t, dtype=np.float64), np.asarray(deformation, dtype=np.float64)
    i = np.flatnonzero(D[:-1] * D[1:] < 0)
    return t[i] - D[i] * (t[i + 1] - t[i]) / (D[i + 1] - D[i])


def oscillation_periods(t, deformation):
    """The full periods of an oscillation about the circle: the times between every other zero
    crossing of the signed deformation."""
    z = zero_crossings(t, deformation)
    return (z[2:] - z[:-2]).tolist()
