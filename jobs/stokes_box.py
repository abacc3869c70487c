"""The Stokes-limit drop in the validation's box, by a second method: the speed the walls leave it,
against which docs/validation/droplet.md compares mpsph's Stokes runs.

    .venv/bin/python jobs/stokes_box.py   # about ten minutes; docs/validation/data/droplet/stokes_box.json

Square box of side L, drop of radius R at the centre; no slip at y = 0, L (the walls, at T = 0 and
T = L: G = 1), free slip and no heat flux at x = 0, L (the symmetry faces), as in
cases/droplet2d.toml.  The drop has viscosity mu_r and conductivity k_r (the ambient's are 1);
density and heat capacity do not enter the steady Stokes limit.  First the temperature,
div(k grad T) = 0 on the grid's nodes (k from each cell's area fraction inside the circle); then
the flow, driven by the surface force on the circle, f = (grad_s sigma + sigma kappa n) delta(r - R),
sigma = sigma_T (T - T_ref) read off the temperature on the circle (sigma0 gives a pressure jump and
no flow).  The stream function solves the variable-viscosity Stokes equation
(d_yy - d_xx)[mu (psi_yy - psi_xx)] + 4 d_xy[mu psi_xy] = curl f (mu at nodes in the first term, at
cell centres in the second: with mu = 1 it is the 13-point biharmonic), with psi = 0 on every face,
d psi/dn = 0 on the no-slip ones and d^2 psi/dn^2 = 0 on the free-slip ones (ghost nodes reflected);
the ring force is spread with Peskin's cosine delta (width 2h each side).  U* is the mean v_y over
the disk over U_R = sigma_T G R / mu, as mpsph measures it.  Each box is solved on grids of 10, 20
and 40 cells per R where the sparse solve allows (about 4e5 unknowns); `extrapolated` is the
first-order Richardson limit of the two finest, 2 U(h) - U(2h) (the interface is smeared over a
cell, and the three grids show the error halving with h at ratios 0.5; at ratios 1 the grids
agree to their scatter, a few parts in 1e3).  Unbounded, U* = 1/(2 (1 + mu_r)(1 + k_r)) (the 2D
Stokes limit the report derives): 0.125 for ratios 1, 0.2222 for ratios 0.5; the largest boxes
come within 1% of it (the table in the report), which checks the method.
"""
import json
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "validation" / "data" / "droplet" / "stokes_box.json"
# box side / R -> grid cells per R: the boxes of the validation's Stokes runs and larger ones for the
# unbounded limit; each at every ratio of RATIOS (mu_r = k_r)
BOXES = {4: (10, 20, 40), 6: (10, 20, 40), 8: (10, 20, 40), 12: (10, 20, 40), 16: (10, 20, 40),
         18: (10, 20), 24: (10, 20), 32: (10, 20)}
RATIOS = (1.0, 0.5)


def second_difference(n):
    """d^2/dx^2 (times h^2) from the n + 2 extended nodes (one ghost each side) to the n inner ones."""
    return sp.diags([np.ones(n), -2 * np.ones(n), np.ones(n)], [0, 1, 2], shape=(n, n + 2))


def restrict(n, lo, hi):
    """Rows lo..hi-1 of the identity on n points."""
    return sp.identity(n, format="csr")[lo:hi]


def extension(N):
    """The extended nodes -1..N+1 (both axes) from the interior unknowns 1..N-1: zero on the faces,
    ghosts odd across x = 0, L (free slip) and even across y = 0, L (no slip)."""
    def one_axis(sign):
        rows, cols, vals = [1 + k for k in range(1, N)], list(range(N - 1)), [1.0] * (N - 1)
        rows += [0, N + 2]
        cols += [0, N - 2]
        vals += [sign, sign]
        return sp.csr_matrix((vals, (rows, cols)), shape=(N + 3, N - 1))
    return sp.kron(one_axis(-1.0), one_axis(1.0), format="csr")


def area_fraction(N, h, R, c, sub=8):
    """Fraction of each cell (i + 1/2, j + 1/2) inside the circle, by sub x sub points."""
    s = (np.arange(sub) + 0.5) / sub
    x = (np.arange(N)[:, None] + s[None, :]).reshape(-1) * h - c
    inside = (x[:, None] ** 2 + x[None, :] ** 2 < R * R).astype(float)
    return inside.reshape(N, sub, N, sub).mean(axis=(1, 3))


def temperature(N, h, k_c):
    """T on the nodes: div(k grad T) = 0, T = 0 at y = 0 and L = N h at y = L, no flux at x = 0, L;
    k_c per cell, the 5-point finite-volume form on the node's dual cell."""
    kx = np.zeros((N, N + 1))      # conductance of the x edge (i, j)-(i+1, j): the cells beside it
    kx[:, 1:-1] = 0.5 * (k_c[:, 1:] + k_c[:, :-1])
    kx[:, 0], kx[:, -1] = 0.5 * k_c[:, 0], 0.5 * k_c[:, -1]
    ky = np.zeros((N + 1, N))
    ky[1:-1, :] = 0.5 * (k_c[1:, :] + k_c[:-1, :])
    ky[0, :], ky[-1, :] = 0.5 * k_c[0, :], 0.5 * k_c[-1, :]
    idx = -np.ones((N + 1, N + 1), dtype=int)
    idx[:, 1:N] = np.arange((N + 1) * (N - 1)).reshape(N + 1, N - 1)
    T = np.zeros((N + 1, N + 1))
    T[:, N] = N * h
    rows, cols, vals, rhs = [], [], [], np.zeros((N + 1) * (N - 1))
    for (di, dj, g) in ((1, 0, lambda i, j: kx[i, j] if i < N else 0.0),
                        (-1, 0, lambda i, j: kx[i - 1, j] if i > 0 else 0.0),
                        (0, 1, lambda i, j: ky[i, j]), (0, -1, lambda i, j: ky[i, j - 1])):
        for i in range(N + 1):
            for j in range(1, N):
                w = g(i, j)
                if w == 0.0:
                    continue
                r = idx[i, j]
                rows.append(r), cols.append(r), vals.append(w)
                q = idx[i + di, j + dj]
                if q >= 0:
                    rows.append(r), cols.append(q), vals.append(-w)
                else:
                    rhs[r] += w * T[i + di, j + dj]
    A = sp.csr_matrix((vals, (rows, cols)), shape=(len(rhs), len(rhs)))
    T[:, 1:N] = spsolve(A.tocsc(), rhs).reshape(N + 1, N - 1)
    return T


def stokes_operator(N, h, mu_n, mu_c):
    """The variable-viscosity stream-function operator on the interior unknowns (module docstring)."""
    D = second_difference(N + 1)                  # extended -1..N+1 -> nodes 0..N
    I_ext_n = restrict(N + 3, 1, N + 2)           # extended -> nodes 0..N, as they are
    Dxx_n, Dyy_n = sp.kron(D, I_ext_n), sp.kron(I_ext_n, D)
    D_in = second_difference(N - 1)               # nodes 0..N -> interior 1..N-1
    I_n_in = restrict(N + 1, 1, N)
    Oxx, Oyy = sp.kron(D_in, I_n_in), sp.kron(I_n_in, D_in)
    # d_xy at the cells from nodes 0..N, and back to the interior nodes from the cells
    d_nc = sp.diags([-np.ones(N), np.ones(N)], [0, 1], shape=(N, N + 1))
    d_cn = sp.diags([-np.ones(N - 1), np.ones(N - 1)], [0, 1], shape=(N - 1, N))
    Dxy_c = sp.kron(d_nc, d_nc) @ sp.kron(I_ext_n, I_ext_n)
    Oxy = sp.kron(d_cn, d_cn)
    P = extension(N)
    A = ((Oyy - Oxx) @ sp.diags(mu_n.reshape(-1)) @ (Dyy_n - Dxx_n)
         + 4.0 * Oxy @ sp.diags(mu_c.reshape(-1)) @ Dxy_c) @ P
    return A.tocsc() / h**4


def u_star(side, per_R, mu_r=1.0, k_r=1.0, R=0.5):
    """U* of the drop in a box of side `side` R, on a grid of `per_R` cells per radius."""
    L = side * R
    N = int(round(side * per_R))
    h = L / N
    xs = np.arange(N + 1) * h
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    c = L / 2
    frac_c = area_fraction(N, h, R, c)
    frac_n = np.zeros((N + 1, N + 1))             # the node's dual cell: its four quarter cells (the
    for a in (0, 1):                              # drop is clear of the faces, where they are cut)
        for b in (0, 1):
            frac_n[a:N + a, b:N + b] += 0.25 * frac_c
    T = temperature(N, h, 1.0 + (k_r - 1.0) * frac_c)
    m = int(8 * np.pi * R / h)                    # ring points, four per cell
    phi = (np.arange(m) + 0.5) * 2 * np.pi / m
    ds = 2 * np.pi * R / m
    px, py = c + R * np.cos(phi), c + R * np.sin(phi)
    # sigma_T = 1, T_ref the centre's T (c): sigma on the ring by bilinear interpolation
    i0, j0 = np.floor(px / h).astype(int), np.floor(py / h).astype(int)
    a, b = px / h - i0, py / h - j0
    sigma = ((1 - a) * (1 - b) * T[i0, j0] + a * (1 - b) * T[i0 + 1, j0] + (1 - a) * b * T[i0, j0 + 1]
             + a * b * T[i0 + 1, j0 + 1]) - c
    dsigma = np.fft.irfft(1j * np.fft.rfftfreq(m, 1.0 / m) * np.fft.rfft(sigma), m) / R   # d sigma / ds
    # grad_s sigma along e_phi, sigma kappa along -e_r (mu = 1 outside: U_R = R)
    fx_k = (-dsigma * np.sin(phi) - sigma / R * np.cos(phi)) * ds
    fy_k = (dsigma * np.cos(phi) - sigma / R * np.sin(phi)) * ds

    def delta(r):
        q = np.abs(r) / h
        return np.where(q < 2, (1 + np.cos(np.pi * q / 2)) / (4 * h), 0.0)
    fx, fy = np.zeros_like(X), np.zeros_like(X)
    for k in range(m):
        box = (slice(i0[k] - 3, i0[k] + 4), slice(j0[k] - 3, j0[k] + 4))
        w = delta(X[box] - px[k]) * delta(Y[box] - py[k])
        fx[box] += fx_k[k] * w
        fy[box] += fy_k[k] * w
    curl = ((fy[2:, 1:-1] - fy[:-2, 1:-1]) - (fx[1:-1, 2:] - fx[1:-1, :-2])) / (2 * h)
    A = stokes_operator(N, h, 1.0 + (mu_r - 1.0) * frac_n, 1.0 + (mu_r - 1.0) * frac_c)
    psi = np.zeros_like(X)
    psi[1:-1, 1:-1] = spsolve(A, curl.reshape(-1)).reshape(N - 1, N - 1)
    v = np.zeros_like(X)
    v[1:-1, :] = -(psi[2:, :] - psi[:-2, :]) / (2 * h)    # v = -d psi/dx
    inside = (X - c) ** 2 + (Y - c) ** 2 < R * R
    # sigma rises toward +y here: the drop moves to -y, toward low sigma
    return float(-v[inside].mean() / R)


def unbounded(r):
    return 1.0 / (2.0 * (1.0 + r) ** 2)


def main():
    rows, boxes = [], []
    for r in RATIOS:
        for side, grids in BOXES.items():
            us = []
            for per_R in grids:
                t0 = time.time()
                us.append(u_star(side, per_R, r, r))
                rows.append({"ratios": r, "side_over_R": side, "cells_per_R": per_R, "u_star": us[-1],
                             "seconds": round(time.time() - t0, 1)})
                print(f"ratios {r:g}, box {side}R, {per_R} cells per R: U* = {us[-1]:.5f} "
                      f"(unbounded {unbounded(r):.4f})", flush=True)
            boxes.append({"ratios": r, "side_over_R": side, "finest": us[-1], "cells_per_R": grids[-1],
                          "extrapolated": 2 * us[-1] - us[-2] if len(us) > 1 else us[-1]})
    OUT.write_text(
        json.dumps({"method": __doc__.splitlines()[0], "rows": rows, "boxes": boxes}, indent=1) + "\n"
    )
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
