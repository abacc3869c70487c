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


def duct(y, z, H=1.0, W=1.0, force_over_nu=8.0, terms=200):
    """Steady flow along a duct of cross-section [0, H] x [0, W], no-slip all round, driven by a body
    force G with G / nu = force_over_nu (8 / H^2 is the plane channel's u_max = 1): the sine series in
    y of the plane profile G y (H - y) / (2 nu), each term cut down by cosh in z (White, Viscous Fluid
    Flow, sec. 3-3.3)."""
    y, z = np.asarray(y, dtype=float), np.asarray(z, dtype=float)
    u = np.zeros(np.broadcast(y, z).shape)
    for n in range(1, 2 * terms, 2):
        k = n * math.pi / H
        # cosh(k (z - W/2)) / cosh(k W/2) without overflow
        decay = (np.exp(-k * z) + np.exp(-k * (W - z))) / (1.0 + math.exp(-k * W))
        u += 4.0 * force_over_nu / (H * k**3) * np.sin(k * y) * (1.0 - decay)
    return u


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
