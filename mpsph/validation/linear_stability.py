"""Linear stability of Rayleigh-Benard convection: the onset the convection scenes are measured against.

Solves the Boussinesq problem of an infinite horizontal layer between two plates at fixed temperatures, heated
from below, for a normal mode exp(i k x + sigma t) of horizontal wavenumber k (Chandrasekhar 1961,
Hydrodynamic and Hydromagnetic Stability, ch. II).  Lengths are in units of the layer height H.

- `critical_rayleigh(k)`: the neutral curve Ra(k) of the stationary problem (exchange of stabilities),
  (D^2 - k^2)^2 w = Ra k^2 theta, (D^2 - k^2) theta = -w, with w = theta = 0 and Dw = 0 (rigid, no-slip
  plates) or D^2 w = 0 (free, stress-free plates) at both plates.  Its minimum, `critical_point()`, is
  the textbook Ra_c = 1707.762, k_c = 3.1163 for rigid plates and 27 pi^4 / 4 = 657.51 at k = pi /
  sqrt(2) for free ones.
- `growth_rate(Ra, k, Pr)`: the largest real part of sigma in free-fall units (velocity U_ff = sqrt(g
  beta dT H), time H / U_ff), where the equations read du/dt + u.grad u = -grad p + sqrt(Pr/Ra) lap u + T
  y and dT/dt + u.grad T = lap T / sqrt(Ra Pr), base state T = 1 - y on y in [0, 1]; linearised, sigma
  (D^2 - k^2) w = sqrt(Pr/Ra) (D^2 - k^2)^2 w - k^2 theta, sigma theta = (D^2 - k^2) theta / sqrt(Ra Pr)
  + w.
- `onset_rayleigh(width)`: the onset in a periodic box of that width, which admits only k = 2 pi m /
  width.

Method: Chebyshev collocation on n points of y in [0, 1], unknowns at the interior points only, so every
boundary condition is built into the operators and no boundary row makes spurious eigenvalues.  theta = 0
and, for free plates, w = D^2 w = 0 are Dirichlet conditions (then (D^2 - k^2)^2 is the Dirichlet
operator squared, since (D^2 - k^2) w vanishes at the plates too); the clamped w = Dw = 0 uses w = (1 -
z^2) g with g = 0 at z = +-1 (Trefethen 2000, Spectral Methods in MATLAB, ch. 14).  The fourth-order
operator has a norm of order n^8, so the eigenproblems are solved for the inverse (compact) operators,
whose largest eigenvalues are the physical modes and are found to round-off; a direct solve loses about
half the digits by n = 40.
"""
import math
from typing import Literal

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

Plates = Literal["rigid", "free"]


def _cheb(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev points z_j = cos(pi j / (n - 1)) on [-1, 1] and the differentiation matrix (Trefethen,
    cheb.m)."""
    z = np.cos(np.pi * np.arange(n) / (n - 1))
    c = np.r_[2.0, np.ones(n - 2), 2.0] * (-1.0) ** np.arange(n)
    dz = z[:, None] - z[None, :]
    d = np.outer(c, 1.0 / c) / (dz + np.eye(n))
    d -= np.diag(d.sum(axis=1))     # diagonal from the rows summing to zero: more accurate than the formula
    return d, z


def _operators(k: float, n: int, plates: Plates) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(D^2 - k^2)^2 and (D^2 - k^2) on w, and (D^2 - k^2) on theta, at the n - 2 interior points of y in [0,
    1]."""
    if plates not in ("rigid", "free"):
        raise ValueError(f"plates must be 'rigid' or 'free', not {plates!r}")
    if not k > 0:
        raise ValueError(f"the wavenumber must be positive, not {k}")
    if n < 5:
        raise ValueError(f"need at least 5 Chebyshev points, not {n}")
    d, z = _cheb(n)
    d2 = d @ d
    k2 = k * k
    eye = np.eye(n - 2)
    lap_t = 4.0 * d2[1:-1, 1:-1] - k2 * eye        # y = (1 + z) / 2, so d/dy = 2 d/dz
    if plates == "free":
        return lap_t @ lap_t, lap_t, lap_t
    # clamped: w = (1 - z^2) g, g = w / (1 - z^2) at the interior and 0 at the plates, then Leibniz's rule
    s = np.diag(np.r_[0.0, 1.0 / (1.0 - z[1:-1] ** 2), 0.0])
    d4w = ((np.diag(1 - z * z) @ d2 @ d2 - 8.0 * np.diag(z) @ d2 @ d - 12.0 * d2) @ s)[1:-1, 1:-1]
    d2w = ((np.diag(1 - z * z) @ d2 - 4.0 * np.diag(z) @ d - 2.0 * np.eye(n)) @ s)[1:-1, 1:-1]
    return 16.0 * d4w - 8.0 * k2 * d2w + k2 * k2 * eye, 4.0 * d2w - k2 * eye, lap_t


def critical_rayleigh(k: float, n: int = 40, plates: Plates = "rigid") -> float:
    """The neutral Rayleigh number Ra(k) of horizontal wavenumber k (in 1/H), from n Chebyshev points."""
    l4, _, lap_t = _operators(k, n, plates)
    # theta = -lap_t^-1 w turns the pair into L4 w = -Ra k^2 lap_t^-1 w, i.e. mu w = -k^2 L4^-1 lap_t^-1 w
    # with mu = 1 / Ra: the smallest positive Ra is the largest positive real mu
    mu = sla.eigvals(-k * k * sla.solve(l4, sla.inv(lap_t)))
    mu = mu[(np.abs(mu.imag) <= 1e-8 * np.abs(mu)) & (mu.real > 0)].real
    if mu.size == 0:
        raise ArithmeticError(f"no positive real Rayleigh number at k = {k}, n = {n}")
    return float(1.0 / mu.max())


def critical_point(n: int = 40, plates: Plates = "rigid") -> tuple[float, float]:
    """(Ra_c, k_c): the minimum of the neutral curve over k in [2, 4.5], which holds both kinds of plates."""
    res = minimize_scalar(lambda k: critical_rayleigh(k, n, plates), bounds=(2.0, 4.5), method="bounded",
                          options={"xatol": 1e-7})
    return float(res.fun), float(res.x)


def growth_rate(Ra: float, k: float, Pr: float, n: int = 40, plates: Plates = "rigid") -> float:
    """The largest real part of the growth rate sigma of wavenumber k, in free-fall units (1 / (H / U_ff))."""
    l4, lap_w, lap_t = _operators(k, n, plates)
    nu, kappa = math.sqrt(Pr / Ra), 1.0 / math.sqrt(Ra * Pr)
    eye, zero = np.eye(n - 2), np.zeros((n - 2, n - 2))
    a = np.block([[nu * l4, -k * k * eye], [eye, kappa * lap_t]])
    b = np.block([[lap_w, zero], [zero, eye]])
    # shift-invert: the eigenvalues 1 / (sigma - s) of (A - s B)^-1 B.  At Ra = Ra(k) sigma = 0 makes A
    # singular, so the shift is off the real axis, where the Rayleigh-Benard spectrum has none (Pellew &
    # Southwell 1940), and of the size of the diffusive rates of the gravest mode
    shift = 1j * (math.pi**2 + k * k) * (nu + kappa)
    mu = sla.eigvals(sla.solve(a - shift * b, b))
    return float(np.max((shift + 1.0 / mu).real))


def admitted_wavenumbers(width: float, count: int = 4) -> list[float]:
    """The first `count` wavenumbers 2 pi m / width a periodic box of that width (in H) admits."""
    return [2.0 * math.pi * m / width for m in range(1, count + 1)]


def onset_rayleigh(width: float, n: int = 40, plates: Plates = "rigid") -> tuple[float, float]:
    """(Ra, k): the lowest neutral Rayleigh number over the wavenumbers a periodic box of that width
    admits."""
    # Ra(k) falls up to k_c and rises after it, so walk up the admitted wavenumbers until it rises: any width
    # works, however many wavenumbers lie below k_c
    m, k = 1, 2.0 * math.pi / width
    ra = critical_rayleigh(k, n, plates)
    while True:
        k_next = 2.0 * math.pi * (m + 1) / width
        ra_next = critical_rayleigh(k_next, n, plates)
        if ra_next >= ra:
            return ra, k
        m, k, ra = m + 1, k_next, ra_next
