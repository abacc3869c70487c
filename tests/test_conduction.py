"""Transient conduction between Dirichlet walls against the Fourier-series solution."""
import numpy as np

from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation
from mpsph.validation.analytic import slab_conduction as fourier_slab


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
