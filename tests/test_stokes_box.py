"""jobs/stokes_box.py, the second method of docs/validation/droplet.md's Stokes limit: with its
walls far away it gives the unbounded 2D limit, U* = 1/(2 (1 + mu_r)(1 + k_r)), at both ratios."""
import importlib.util
from pathlib import Path

import pytest

spec = importlib.util.spec_from_file_location(
    "stokes_box", Path(__file__).resolve().parents[1] / "jobs" / "stokes_box.py"
)
stokes_box = importlib.util.module_from_spec(spec)
spec.loader.exec_module(stokes_box)


@pytest.mark.parametrize("ratio, tol", [(1.0, 0.01), (0.5, 0.05)])
@pytest.mark.slow
def test_far_walls_give_the_unbounded_limit(ratio, tol):
    """24R box, 10 cells per R: measured -0.2% (ratios 1) and -4.3% (ratios 0.5; its grid error
    is first order: -1.0% extrapolated from 10 and 20 cells per R, the report's table)."""
    u = stokes_box.u_star(24, 10, ratio, ratio)
    assert u == pytest.approx(stokes_box.unbounded(ratio), rel=tol)


def test_the_drop_s_conductivity_and_viscosity_slow_it_as_the_limit_says():
    """In the 8R box the ratio of the two ratios' speeds (the walls' effect nearly cancels)
    against the unbounded ratio 0.2222/0.125 = 1.778: measured 1.682 at 10 cells per R."""
    q = stokes_box.u_star(8, 10, 0.5, 0.5) / stokes_box.u_star(8, 10)
    assert q == pytest.approx(stokes_box.unbounded(0.5) / stokes_box.unbounded(1.0), rel=0.07)
