"""The Stokes-limit drop of equal properties (every ratio 1) in the validation's box, by a second
method: the speed the walls leave it, against which docs/validation/droplet.md compares mpsph's
Stokes runs.

    .venv/bin/python jobs/stokes_box.py          # about five minutes; writes docs/validation/data/droplet/stokes_box.json

With every ratio 1 the drop is the ambient fluid itself and the temperature stays linear, so the
flow is single-fluid Stokes flow driven by the surface force on the circle of radius R,
f = (grad_s sigma + sigma kappa) delta(r - R), sigma = sigma0 + sigma_T G (y - y_c) (sigma0 gives
a pressure jump and no flow).  Square box of side L, drop at the centre: no slip at y = 0, L (the
walls at fixed T), free slip at x = 0, L (the symmetry faces), as in cases/droplet2d.toml.  The
stream function solves mu lap^2 psi = curl f with psi = 0 on every face, d psi/dn = 0 on the no-slip
ones and d^2 psi/dn^2 = 0 on the free-slip ones (ghost nodes reflected), by the 13-point
biharmonic stencil on a grid of R/h cells per radius; the ring force is spread with Peskin's
cosine delta (width 2h each side).  U* is the mean v_y over the disk over U_R = sigma_T G R / mu,
as mpsph measures it.  In an unbounded fluid U* = 1/8 (the 2D Stokes limit the report derives);
the largest boxes here come within 1% of it (the table in the report), which checks the method.
"""
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "validation" / "data" / "droplet" / "stokes_box.json"
# (box side / R, grid cells per R): the boxes of the validation's Stokes runs, two grids each where
# the dense solve allows, and larger boxes for the unbounded limit
GRIDS = ((4, 10), (4, 15), (6, 10), (6, 15), (8, 10), (8, 15), (12, 7), (12, 10), (16, 5), (16, 7), (24, 4))
# the 13-point stencil of lap^2 (times h^4)
STENCIL = {(0, 0): 20.0, (1, 0): -8.0, (-1, 0): -8.0, (0, 1): -8.0, (0, -1): -8.0,
           (1, 1): 2.0, (1, -1): 2.0, (-1, 1): 2.0, (-1, -1): 2.0,
           (2, 0): 1.0, (-2, 0): 1.0, (0, 2): 1.0, (0, -2): 1.0}


def biharmonic(N, h):
    """lap^2 on the (N - 1)^2 interior nodes; psi = 0 on the faces, ghosts reflected: odd across
    x = 0, L (free slip: psi_xx = 0), even across y = 0, L (no slip: psi_y = 0)."""
    n = N - 1
    A = np.zeros((n * n, n * n))
    for i in range(1, N):
        for j in range(1, N):
            r = (i - 1) * n + (j - 1)
            for (a, b), v in STENCIL.items():
                p, q, s = i + a, j + b, 1.0
                if p < 0 or p > N:
                    p, s = (-p if p < 0 else 2 * N - p), -s
                if q < 0 or q > N:
                    q = -q if q < 0 else 2 * N - q
                if p in (0, N) or q in (0, N):
                    continue
                A[r, (p - 1) * n + (q - 1)] += s * v / h**4
    return A


def u_star(side, per_R, R=0.5):
    """U* of the drop in a box of side `side` R, on a grid of `per_R` cells per radius."""
    L = side * R
    N = int(round(side * per_R))
    h = L / N
    xs = np.arange(N + 1) * h
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    c = L / 2
    m = int(8 * np.pi * R / h)                          # ring points, four per cell
    phi = (np.arange(m) + 0.5) * 2 * np.pi / m
    ds = 2 * np.pi * R / m
    # mu = 1, sigma_T G = 1: grad_s sigma = cos(phi) e_phi, sigma kappa = -sin(phi) e_r (inward)
    fx_k = (-np.sin(phi) * np.cos(phi) - np.sin(phi) * np.cos(phi)) * ds
    fy_k = (np.cos(phi) * np.cos(phi) - np.sin(phi) * np.sin(phi)) * ds
    px, py = c + R * np.cos(phi), c + R * np.sin(phi)

    def delta(r):
        a = np.abs(r) / h
        return np.where(a < 2, (1 + np.cos(np.pi * a / 2)) / (4 * h), 0.0)
    fx, fy = np.zeros_like(X), np.zeros_like(X)
    for k in range(m):
        i0, j0 = int(px[k] / h), int(py[k] / h)
        box = (slice(i0 - 3, i0 + 4), slice(j0 - 3, j0 + 4))
        w = delta(X[box] - px[k]) * delta(Y[box] - py[k])
        fx[box] += fx_k[k] * w
        fy[box] += fy_k[k] * w
    curl = ((fy[2:, 1:-1] - fy[:-2, 1:-1]) - (fx[1:-1, 2:] - fx[1:-1, :-2])) / (2 * h)
    psi = np.zeros_like(X)
    psi[1:-1, 1:-1] = np.linalg.solve(biharmonic(N, h), curl.reshape(-1)).reshape(N - 1, N - 1)
    v = np.zeros_like(X)
    v[1:-1, :] = -(psi[2:, :] - psi[:-2, :]) / (2 * h)    # v = -d psi/dx
    inside = (X - c) ** 2 + (Y - c) ** 2 < R * R
    # sigma rises toward +y here (sigma_T G = 1): the drop moves to -y, toward low sigma; U_R = R
    return float(-v[inside].mean() / R)


def main():
    rows = []
    for side, per_R in GRIDS:
        u = u_star(side, per_R)
        rows.append({"side_over_R": side, "cells_per_R": per_R, "u_star": u})
        print(f"box {side}R, {per_R} cells per R: U* = {u:.4f} (unbounded 0.125)", flush=True)
    OUT.write_text(json.dumps({"method": __doc__.splitlines()[0], "rows": rows}, indent=1) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
