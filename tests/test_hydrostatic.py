"""A closed box of fluid under gravity: hydrostatic pressure, particles at rest."""
import numpy as np
import pytest

from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation


@pytest.mark.slow
def test_hydrostatic_pressure_and_rest(case_path):
    case = load(case_path("hydrostatic2d"))
    sim = Simulation(case)
    run(case, None, progress=False, sim=sim)
    sim.refresh()
    f = sim.fluid
    y, p = sim.p.x[f, 1], sim.p.p[f]
    g = -case.gravity[1]
    H = case.size[1]
    # in a closed box the pressure level is set by the mass; compare p - p_mean with rho g (y_mean - y)
    rho = sim.p.rho[f]
    expected = g * case.rho0 * (y.mean() - y)
    dev = np.abs((p - p.mean()) - expected).max()
    assert dev < 0.01 * case.rho0 * g * H, f"max deviation {dev / (case.rho0 * g * H):.4f} of rho g H"
    slope = np.polyfit(y, p, 1)[0]
    assert abs(-slope / (rho.mean() * g) - 1.0) < 0.01
    vmax = np.sqrt(np.einsum("ij,ij->i", sim.p.v[f], sim.p.v[f])).max()
    assert vmax < 0.01 * np.sqrt(g * H), f"max speed {vmax:.3g}"
