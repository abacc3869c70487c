"""Body-force-driven channel flow against the parabolic (Poiseuille) profile, and in 3D (a square duct)
against the duct's series."""
from pathlib import Path

import numpy as np
import pytest

from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation
from mpsph.validation.analytic import duct, poiseuille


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


def test_the_duct_series_is_the_plane_profile_far_from_its_side_walls_and_known_at_its_centre():
    """The duct's series (mpsph.validation.analytic.duct): a duct 100 wide is the plane channel in its
    middle; the square duct's centre speed is 0.5893 of the plane channel's (u_max = 0.2947 G b^2 / mu
    for the half-side b, White, Viscous Fluid Flow, table 3-2, against G (2b)^2 / (8 mu)); the walls
    hold no speed."""
    y = np.linspace(0.0, 1.0, 11)
    assert duct(y, 50.0, W=100.0) == pytest.approx(poiseuille(y), abs=1e-5)   # the 200 terms' tail
    assert duct(0.5, 0.5) == pytest.approx(0.2947 * 8 / 4, rel=2e-4)
    assert np.abs(duct(y, 0.0)).max() < 1e-12 and np.abs(duct(0.0, y)).max() < 1e-12


@pytest.mark.slow
def test_the_3d_duct_flow_is_the_series_within_its_limit(case_path):
    """The channel in 3D between walls in y and z, by the cube's method (jobs/verify.py's duct scene),
    at resolution 10: the steady profile against the duct's series, within the scene's limit, 4% (measured
    2.8% of the centre speed; 0.8% at 20)."""
    import sys
    sys.path.insert(0, str(Path(case_path("channel2d")).parents[1] / "jobs"))
    from verify import SCENES
    case = load(case_path("channel2d"), [*SCENES["duct"][1], "geometry.resolution=10"])
    sim = Simulation(case)
    run(case, None, progress=False, sim=sim)
    f = sim.fluid
    err, limit = SCENES["duct"][-1](case, sim, None), SCENES["duct"][6]
    assert err < limit, f"max error {err:.4f} of the centre speed, over {limit}"
    assert np.abs(sim.p.v[f, 1:]).max() < 0.01
