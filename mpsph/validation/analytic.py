"""Analytic solutions the verification scenes are measured against (tests and jobs/verify.py)."""
import math

import numpy as np


def slab_conduction(x, t, terms=400):
    """T(x, t) between T(0) = 1 and T(1) = 0 from T = 0 at t = 0, unit diffusivity (Fourier series)."""
    n = np.arange(1, terms + 1)[:, None]
    return (1.0 - x) - np.sum(
        2.0 / (n * np.pi) * np.sin(n * np.pi * x) * np.exp(-((n * np.pi) ** 2) * t), axis=0
    )


def poiseuille(y, H=1.0, u_max=1.0):
    """Plane Poiseuille profile between walls at y = 0 and y = H."""
    return 4.0 * u_max * y * (H - y) / H**2


def taylor_green_mode(x):
    """The unit-period Taylor-Green mode u = -cos(2 pi x) sin(2 pi y), v = sin(2 pi x) cos(2 pi y) at x."""
    k = 2 * math.pi
    return np.stack(
        [-np.cos(k * x[:, 0]) * np.sin(k * x[:, 1]), np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])], axis=1
    )


def taylor_green_amplitude(x, v):
    """Least-squares amplitude of a velocity field onto the Taylor-Green mode."""
    mode = taylor_green_mode(x)
    return float(np.sum(v * mode) / np.sum(mode * mode))


def taylor_green_rate(nu):
    """Decay rate of the Taylor-Green velocity amplitude, exp(-8 pi^2 nu t)."""
    return 8.0 * math.pi**2 * nu
