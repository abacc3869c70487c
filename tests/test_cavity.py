"""Heated cavity at Ra = 1e3, coarse: Nu-bar against de Vahl Davis (1983)."""
import pytest

from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.validation.reference import DE_VAHL_DAVIS


@pytest.mark.slow
def test_cavity_ra1e3_coarse_nusselt_within_3_percent(case_path, tmp_path):
    case = load(case_path("cavity2d"), ["physics.Ra=1e3", "geometry.resolution=25", "run.end_time=15"])
    s = run(case, str(tmp_path), progress=False)
    ref = DE_VAHL_DAVIS[1e3]["nu_mean"]
    assert abs(s["nu_mean"] / ref - 1) < 0.03, s
    # at steady state the whole-cavity and both wall averages agree
    assert abs(s["nu_hot"] / s["nu_mean"] - 1) < 0.05, s
    assert abs(s["nu_cold"] / s["nu_mean"] - 1) < 0.05, s
