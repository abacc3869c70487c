"""Body-force-driven channel flow against the parabolic (Poiseuille) profile."""
import numpy as np
import pytest

from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation
from mpsph.validation.analytic import poiseuille


@pytest.mark.slow
def test_poiseuille_profile_within_2_percent(case_path):
    case = load(case_path("channel2d"))
    sim = Simulation(case)
    run(case, None, progress=False, sim=sim)
    f = sim.fluid
    y, u = sim.p.x[f, 1], sim.p.v[f, 0]
    H = case.size[1]
    exact = poiseuille(y, H)                  # u_max = 1 by construction of the case
    err = np.abs(u - exact).max()
    assert err < 0.02, f"max error {err:.4f} of u_max"
    # the cross-stream velocity stays negligible
    assert np.abs(sim.p.v[f, 1]).max() < 0.01
