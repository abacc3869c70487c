"""Linear stability of a box heated from below, in 2D or 3D: height 1 along y, the given horizontal
sizes, no-slip walls all round, conducting plates at the bottom and top (the base state T = 1 - y) and
adiabatic side walls: the square of cases/benard2d.toml and the cube of cases/benard_cube.toml.  Their
onsets (2585.02 in the unit square, Ouertatani et al. 2008; 3389 in the cube, Puigjaner et al. 2004:
mpsph.validation.reference) and their growth rates are what the boxes' onsets in
docs/validation/benard.md are measured against.

The velocity u, the pressure p and the temperature perturbation theta, in units of H and H^2/kappa:
sigma u = -grad p + Pr lap u + Ra Pr theta e_y, div u = 0, sigma theta = lap theta + u_y, with u = 0 on
every wall, theta = 0 on the plates and d theta/dn = 0 on the sides.  Second-order finite differences
on a staggered (MAC) grid of spacing 1/n: each velocity component on the faces normal to it, p and
theta at the cell centres, a wall's condition on a centred field by the ghost cell that mirrors the
first interior one (negated for u = 0 and theta = 0), the pressure's constant fixed by setting it to
zero in the first cell; one continuity row is redundant, and is the one replaced.  Solved as a sparse
generalized eigenproblem by shift-invert (one LU factorisation).  In the square the onset falls at
second order: 2423.53, 2540.62, 2573.61, 2582.15 for n = 10, 20, 40, 80, whose Richardson limit from
40 and 80 is 2584.99; in the cube 3031.99, 3209.45, 3282.70, 3339.65 for n = 8, 12, 16, 24 (the factor
of n = 24 takes minutes), three grids whose convergence study (mpsph.validation.convergence) is what
the report quotes."""
import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, eigs, splu

UP = 1   # the vertical axis


def _cells(size, n):
    """Cells per axis, height 1 along UP: a size off the grid (size * n not whole) is refused."""
    size = tuple(float(s) for s in size)
    if len(size) not in (2, 3) or size[UP] != 1.0:
        raise ValueError(f"box stability: size is (width, 1) or (width, 1, depth), got {size}")
    cells = [round(s * n) for s in size]
    if n < 4 or any(abs(c - s * n) > 1e-9 or c < 4 for c, s in zip(cells, size)):
        raise ValueError(f"box stability: size * n must be whole numbers of at least 4, got {size} * {n}")
    return cells


def _system(size, n, Pr):
    """(A, B, M) of sigma M q = (A + Ra B) q, q = (each velocity component, p, theta) flattened in C
    order per field: B the buoyancy, Pr theta in the vertical momentum; M the identity on the velocities
    and theta, zero on p."""
    cells = _cells(size, n)
    d, h = len(cells), 1.0 / n

    def second(m, end):
        # the second difference of m points, `end` added at both ends: 0 where the wall's value is a
        # node of the field (zero there), -1 for a mirrored ghost of opposite sign, +1 of equal sign
        e = np.ones(m)
        return sp.diags([e[:-1], -2 * e + np.r_[end, np.zeros(m - 2), end], e[:-1]], [-1, 0, 1]) / h**2

    def along(axis, op, shape):
        out = sp.identity(1)
        for b in range(d):
            out = sp.kron(out, op if b == axis else sp.identity(shape[b]))
        return out.tocsr()

    diff = [sp.diags([-np.ones(m - 1), np.ones(m - 1)], [0, 1], shape=(m - 1, m)) / h for m in cells]
    faces = [[m - (b == c) for b, m in enumerate(cells)] for c in range(d)]
    lap_u = [sum(along(a, second(faces[c][a], 0.0 if a == c else -1.0), faces[c]) for a in range(d))
             for c in range(d)]
    grad = [along(c, diff[c], cells) for c in range(d)]
    lap_t = sum(along(a, second(cells[a], -1.0 if a == UP else 1.0), cells) for a in range(d))
    # theta at the centres to u_y's faces (the mean of the two cells), and back as its transpose
    to_face = along(UP, abs(diff[UP]) * (0.5 * h), cells)
    sizes = [m.shape[0] for m in lap_u] + [lap_t.shape[0]] * 2
    blocks = [[None] * (d + 2) for _ in range(d + 2)]
    for c in range(d):
        blocks[c][c] = Pr * lap_u[c]
        blocks[c][d] = -grad[c]
        blocks[d][c] = -grad[c].T
    blocks[d + 1][UP] = to_face.T
    blocks[d + 1][d + 1] = lap_t
    blocks[d][d] = sp.csr_matrix((sizes[d], sizes[d]))
    a = sp.bmat(blocks).tolil()
    first_p = sum(sizes[:d])
    a[first_p, :] = 0.0
    a[first_p, first_p] = 1.0
    start = [sum(sizes[:i]) for i in range(d + 2)]
    b = sp.coo_matrix(Pr * to_face)
    buoyancy = sp.csc_matrix((b.data, (b.row + start[UP], b.col + start[d + 1])), shape=a.shape)
    mass = np.ones(sum(sizes))
    mass[first_p:first_p + sizes[d]] = 0.0
    return a.tocsc(), buoyancy, sp.diags(mass).tocsc()


def _spectrum(a, m, shift, k):
    """The k eigenvalues lam of lam m q = a q nearest `shift` (shift-invert on one LU of a - shift m)."""
    lu = splu((a - shift * m).tocsc())
    op = LinearOperator(a.shape, matvec=lambda x: lu.solve(m @ x), dtype=float)
    return shift + 1.0 / eigs(op, k=k, return_eigenvectors=False)


def onset_at(size, n, guess):
    """The lowest stationary onset Ra on the grid of spacing 1/n, searched near `guess`: with sigma = 0
    and Pr = 1 (the onset is Pr's alike), A(Ra) = A(0) + Ra B is an eigenproblem in Ra."""
    a, buoyancy, _ = _system(size, n, 1.0)
    vals = _spectrum(a, -buoyancy, guess, 4)
    real = vals[(np.abs(vals.imag) <= 1e-8 * np.abs(vals)) & (vals.real > 0)].real
    return float(real.min())


def growth_rate_at(Ra, Pr, size, n):
    """The largest real part of the growth rate on the grid of spacing 1/n, in free-fall units (time
    H / sqrt(g beta dT H)), searched near 0.05 of them (the gravest mode near its onset)."""
    a, buoyancy, m = _system(size, n, Pr)
    free_fall = math.sqrt(Ra * Pr)
    return float(_spectrum(a + Ra * buoyancy, m, 0.05 * free_fall, 6).real.max()) / free_fall


def _richardson(solve, n):
    """The second-order Richardson limit of solve(n) and solve(2 n)."""
    coarse, fine = solve(n), solve(2 * n)
    return fine + (fine - coarse) / 3.0


def box_onset(size=(1.0, 1.0), n=40, guess=2500.0):
    """The onset Rayleigh number of the box (the lowest stationary mode: a single roll in the square),
    the Richardson limit of grids n and 2n."""
    return _richardson(lambda m: onset_at(size, m, guess), n)


def box_growth_rate(Ra, Pr, size=(1.0, 1.0), n=40):
    """The growth rate of growth_rate_at, the Richardson limit of grids n and 2n."""
    return _richardson(lambda m: growth_rate_at(Ra, Pr, size, m), n)
