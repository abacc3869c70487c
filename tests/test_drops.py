"""Bi-phase drops (docs/model.md §4, §9): the Laplace pressure of a drop at rest in 2D and 3D, the
oscillation of a drop released deformed, and the thermocapillary migration of a drop with its
controls (no Marangoni stress: no motion; all property ratios 1: the rate the ratios give) and
against the reference simulation of the same scene (Ma 2013, mpsph.validation.reference)."""
import numpy as np
import pytest

from mpsph.io import summary as summary_io
from mpsph.measures import drops
from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.validation.reference import MA_2013_U_STAR


def summary(case_path, name, *sets):
    return run(load(case_path(name), list(sets)), progress=False)


@pytest.mark.slow
def test_laplace_pressure_2d_within_3_percent(case_path):
    """R/dx = 15: the pressure jump within 3% of sigma/R, spurious currents below 1% of the
    capillary velocity sigma0/mu (= 1/Ca = 1 here)."""
    s = summary(case_path, "laplace2d", "run.end_time=2.0")
    assert s["R_over_dx"] == pytest.approx(15.0)
    assert abs(s["dp_error"]) < 0.03, s["dp_error"]
    assert s["v_spurious_max"] < 1e-2, s["v_spurious_max"]
    assert abs(s["deformation"]) < 1e-3
    assert s["failed"] == []


@pytest.mark.slow
def test_laplace_pressure_3d_within_3_percent(case_path):
    """R/dx = 8, 2 sigma/R: every check of the run within 3% (started at the Laplace pressure,
    the jump must stay there), five checks to t = 0.3, a fifth of the capillary time: measured
    within 0.4%; with the paper's curvature (eq. 9, 10% too large on a circle; tried) the jump
    is 4.7% high by the third check and 11.3% by the fifth."""
    s = summary(case_path, "laplace3d", "run.end_time=0.3", "run.check_every=5")
    assert s["R_over_dx"] == pytest.approx(8.0)
    errors = [dp / s["dp_laplace"] - 1 for dp in summary_io.history(s, "dp_measured")]
    assert len(errors) >= 4 and max(abs(e) for e in errors) < 0.03, errors
    assert s["v_spurious_max"] < 2e-2


def test_lamb_period_and_measured_periods():
    """Lamb's formula reduces to Rayleigh's for a drop in vacuum (3D n = 2: omega^2 = 8 sigma /
    (rho R^3)); the periods of a sampled, damped cosine are its period."""
    assert drops.lamb_period(3, 1.0, 1.0, 1.0, 0.0) == pytest.approx(2 * np.pi / np.sqrt(8.0))
    assert drops.lamb_period(2, 0.05, 0.5, 1.0, 1.0) == pytest.approx(2 * np.pi / np.sqrt(1.2))
    t = np.linspace(0.0, 20.0, 2001)
    p = drops.oscillation_periods(t, 0.1 * np.exp(-0.05 * t) * np.cos(2 * np.pi * t / 3.0))
    assert len(p) == 11 and np.allclose(p, 3.0, atol=1e-3), p


@pytest.mark.long
@pytest.mark.slow
def test_oscillation_period_within_5_percent_of_lamb(case_path):
    """The n = 2 oscillation of a drop released from an ellipse, the case's settings at its
    R/dx = 20 in a 4R box (its 10R box costs six times more), to t = 5, past the second zero
    crossing of the deformation: twice the first half period (between the first two crossings)
    longer than Lamb's inviscid period, by less than 5%.  Measured +1.5% (the first full period of
    the same run, to t = 8: +4.6%; in the 6R box +4.0%, in the 10R box +3.4%:
    docs/validation/droplet.md).  With the surface tension 9% weaker (Ca 0.011 against the
    reference's 0.01; tried) it is +7.1%."""
    s = summary(case_path, "oscillation2d", "geometry.size=[2.0,2.0]", "geometry.drop.center=[1.0,1.0]",
                "run.end_time=5.0")
    assert s["period_lamb"] == pytest.approx(2 * np.pi / np.sqrt(1.2))
    t, deformation = summary_io.history(s, "t"), summary_io.history(s, "deformation")
    z = drops.zero_crossings(t, deformation)
    assert len(z) >= 2, z
    ratio = 2 * (z[1] - z[0]) / s["period_lamb"]
    assert 1.0 < ratio < 1.05, ratio


# R/dx = 10 to t U_R/R = 2, checked every 25 steps: one run for the direction, the rate against the
# equal-properties drop's at t U_R/R = 1, and the plateau
MIGRATION = ["geometry.resolution=20", "run.end_time=1.0", "run.check_every=25"]


@pytest.fixture(scope="module")
def migration(case_path):
    return summary(case_path, "droplet2d", *MIGRATION)


@pytest.mark.long
@pytest.mark.slow
def test_drop_migrates_toward_the_hot_wall(migration):
    s = migration
    cx, cy = s["centroid"]
    assert cy > 1.0 + 0.05, "the drop moved less than 0.1 R toward the hot wall"
    assert abs(cx - 1.0) < 1e-4, "the symmetric scene drifted sideways"
    t, u = np.array(s["u_star_history"]).T
    u = u[t <= 0.5 * t[-1]]          # the rise, to t U_R/R = 1 (the hot wall slows it later)
    assert u[len(u) // 4] < u[-1] and 0.1 < u[-1] < 0.3, u
    # rising toward a plateau: the last quarter changes far less than the first
    q = len(u) // 4
    assert abs(u[-1] - u[-q]) < 0.25 * (u[q] - u[0]), u


@pytest.mark.slow
def test_no_marangoni_stress_no_migration(case_path):
    """To t U/R = 0.5, a quarter of the migration run's time: the centroid moves 5e-9 and U* is 4e-7
    (measured); with the Marangoni stress left on (tried) the drop has moved 0.025 by then at
    U* 0.145."""
    s = summary(case_path, "droplet2d", "geometry.resolution=20", "run.end_time=0.25", "run.check_every=25",
                "physics.marangoni=false")
    assert abs(s["centroid"][1] - 1.0) < 1e-3 and s["u_star"] < 5e-3, (s["centroid"], s["u_star"])


@pytest.mark.long
@pytest.mark.slow
def test_equal_properties_migrate_at_the_rate_the_ratios_give(case_path, migration):
    """Stokes limit, 2D: U* = 1 / (2 (1 + mu_r)(1 + k_r)) (docs/validation/droplet.md): 0.125 for
    ratios 1 against 0.2222 for 0.5.  The walls and the finite Re and Ma change each, so the
    ratio of the two runs is compared, within 15%."""
    s = summary(case_path, "droplet2d", "geometry.resolution=20", "run.end_time=0.5", "run.check_every=25",
                "physics.ratios={rho=1.0, mu=1.0, kappa=1.0, cp=1.0}")
    assert s["u_star"] > 0.05
    t, u = np.array(migration["u_star_history"]).T
    ratio = s["u_star"] / np.interp(s["t_end"], t, u)
    assert ratio == pytest.approx(0.125 / (1 / (2 * 1.5 * 1.5)), rel=0.15), ratio


@pytest.mark.long
@pytest.mark.slow
def test_migration_plateau_against_the_reference_simulation(migration):
    """cases/droplet2d.toml at R/dx 10 to t U_R/R = 2: the mean U* over t U_R/R 1 to 2 against Ma
    (2013)'s 0.1412 over the same window, within 10%.  Measured +7.8% with the case's three
    passes of the curvature average, checked every 25 steps (+7.5% every 50), +6.7% with one
    (R/dx 15: -1.6%, +2.7%; docs/validation/droplet.md); +21% before the viscous force of the viscosity jump
    (mpsph.sph.interface.viscous_jump_at), which this test exists to keep."""
    s = migration
    t, u = np.array(s["u_star_history"]).T
    t = t / s["radius"]
    t_ref, u_ref = np.array(MA_2013_U_STAR).T
    window, ref_window = (t >= 1.0) & (t <= 2.0), (t_ref >= 1.0) & (t_ref <= 2.0)
    plateau, reference = u[window].mean(), u_ref[ref_window].mean()
    assert reference == pytest.approx(0.1412, abs=1e-4)
    assert plateau == pytest.approx(reference, rel=0.10), plateau


@pytest.mark.slow
def test_stokes_limit_with_the_surface_stress_against_the_second_method(case_path):
    """The drop at Re = Ma = 0.01, ratios 1, in the 4R box at R/dx 8 to t = 0.04 (two viscous
    times of the half box) with the surface stress's form: the mean U* over the second half
    against jobs/stokes_box.py's Stokes solution of the same box, 0.0924 (extrapolated to zero
    cell size; docs/validation/data/droplet/stokes_box.json), within 5%.  Measured -3.0% (R/dx 10:
    -2.9%, R/dx 15: -1.8%); with sigma_T scaled by 1.1 in the stress (tried) it is +6.7% (R/dx 10:
    +6.9%)."""
    L = 2.0
    s = summary(case_path, "droplet2d", "physics.Re=0.01", "physics.Ma=0.01", "physics.T_ref=1.0",
                "physics.ratios={rho=1.0, mu=1.0, kappa=1.0, cp=1.0}", "numerics.surface_force=stress",
                "geometry.resolution=16", f"run.end_time={0.01 * L * L}", "run.check_every=20")
    t, u = np.array(s["u_star_history"]).T
    assert u[t >= 0.5 * t[-1]].mean() == pytest.approx(0.0924, rel=0.05)
