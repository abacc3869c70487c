"""Transient conduction between Dirichlet walls against the Fourier-series solution."""
import numpy as np

from mpsph.case import load
from mpsph.runner import run
from mpsph.solver import Simulation


def fourier_slab(x, t, terms=400):
    """T(x, t) for T(0) = 1, T(1) = 0, T(x, 0) = 0 and unit diffusivity."""
    n = np.arange(1, terms + 1)[:, None]
    return (1.0 - x) - np.sum(2.0 / (n * np.pi) * np.sin(n * np.pi * x) * np.exp(-(n * np.pi) ** 2 * t), axis=0)


def test_slab_matches_fourier_series_at_dx_1_50(case_path):
    case = load(case_path("conduction2d"))
    assert case.dx == 1 / 50
    sim = Simulation(case)
    run(case, None, progress=False, sim=sim)
    f = sim.fluid
    x, T = sim.p.x[f, 0], sim.p.T[f]
    exact = fourier_slab(x, sim.t)
    err = np.abs(T - exact).max()
    # mid-transient: the profile is far from both the initial and the steady state
    assert 0.2 < exact.max() - exact.min()
    assert np.abs(exact - (1 - x)).max() > 0.2
    assert err < 0.01, f"max error {err:.4f} of dT"
