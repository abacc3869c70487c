"""Bi-phase drops (DESIGN §4, §8): the Laplace pressure of a drop at rest in 2D and 3D, and the
thermocapillary migration of a drop with its controls (no Marangoni stress: no motion; all
property ratios 1: the rate the ratios give)."""
import numpy as np
import pytest

from mpsph.case import load
from mpsph.runner import run


def summary(case_path, name, *sets):
    return run(load(case_path(name), list(sets)), progress=False)


def test_laplace_pressure_2d_within_3_percent(case_path):
    """R/dx = 15: the pressure jump within 3% of sigma/R, spurious currents below 1% of the
    capillary velocity sigma0/mu (= 1/Ca = 1 here)."""
    s = summary(case_path, "laplace2d", "run.end_time=2.0")
    assert s["R_over_dx"] == pytest.approx(15.0)
    assert abs(s["dp_error"]) < 0.03, s["dp_error"]
    assert s["v_spurious_max"] < 1e-2, s["v_spurious_max"]
    assert abs(s["deformation"]) < 1e-3


def test_laplace_pressure_3d_within_3_percent(case_path):
    """R/dx = 8, 2 sigma/R: every check of the run within 3% (started at the Laplace pressure,
    the jump must stay there)."""
    s = summary(case_path, "laplace3d", "run.end_time=0.6", "run.check_every=10")
    assert s["R_over_dx"] == pytest.approx(8.0)
    errors = [r[s["drop_history_columns"].index("dp_measured")] / s["dp_laplace"] - 1 for r in s["drop_history"]]
    assert len(errors) >= 4 and max(abs(e) for e in errors) < 0.03, errors
    assert s["v_spurious_max"] < 2e-2


MIGRATION = ["geometry.resolution=20", "run.end_time=0.5", "run.check_every=25"]   # R/dx = 10, t U/R = 1


@pytest.fixture(scope="module")
def migration(case_path):
    return summary(case_path, "droplet2d", *MIGRATION)


def test_drop_migrates_toward_the_hot_wall(migration):
    s = migration
    cx, cy = s["centroid"]
    assert cy > 1.0 + 0.05, "the drop moved less than 0.1 R toward the hot wall"
    assert abs(cx - 1.0) < 1e-4, "the symmetric scene drifted sideways"
    u = np.array([r[1] for r in s["u_star_history"]])
    assert u[len(u) // 4] < u[-1] and 0.1 < u[-1] < 0.3, u
    # rising toward a plateau: the last quarter changes far less than the first
    q = len(u) // 4
    assert abs(u[-1] - u[-q]) < 0.25 * (u[q] - u[0]), u


def test_no_marangoni_stress_no_migration(case_path):
    s = summary(case_path, "droplet2d", *MIGRATION, "physics.marangoni=false")
    assert abs(s["centroid"][1] - 1.0) < 1e-3 and s["u_star"] < 5e-3, (s["centroid"], s["u_star"])


def test_equal_properties_migrate_at_the_rate_the_ratios_give(case_path, migration):
    """Stokes limit, 2D: U* = 1 / (2 (1 + mu_r)(1 + k_r)) (docs/validation/droplet.md): 0.125 for
    ratios 1 against 0.2222 for 0.5.  The walls and the finite Re and Ma change each, so the
    ratio of the two runs is compared, within 15%."""
    s = summary(case_path, "droplet2d", *MIGRATION, "physics.ratios={rho=1.0, mu=1.0, kappa=1.0, cp=1.0}")
    assert s["u_star"] > 0.05
    ratio = s["u_star"] / migration["u_star"]
    assert ratio == pytest.approx(0.125 / (1 / (2 * 1.5 * 1.5)), rel=0.15), ratio
