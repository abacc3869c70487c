"""Rayleigh-Benard linear stability (mpsph.validation.linear_stability) against the textbook onset and
analytic free plates, and the boxes' (mpsph.validation.box_stability: the square and the cube) against
their published onsets."""
import itertools
import math
from pathlib import Path

import pytest

from mpsph.setup.case import load
from mpsph.validation import convergence
from mpsph.validation.box_stability import box_growth_rate, box_onset, onset_at
from mpsph.validation.linear_stability import (
    admitted_wavenumbers,
    critical_point,
    critical_rayleigh,
    growth_rate,
    onset_rayleigh,
)
from mpsph.validation.reference import CUBE_BELOW_ONSET, SQUARE_BELOW_ONSET

RA_C, K_C = (
    1707.762,
    3.1163,
)  # rigid plates: Chandrasekhar 1961, Hydrodynamic and Hydromagnetic Stability, §II


def free_rayleigh(k):
    """Neutral curve of free (stress-free) plates, whose modes are sin(pi y): Ra(k) = (pi^2 + k^2)^3 / k^2."""
    return (math.pi**2 + k * k) ** 3 / (k * k)


def free_growth_rate(Ra, k, Pr):
    """Growth rate of sin(pi y) between free plates in free-fall units: the larger root of
    a (sigma + nu a)(sigma + kappa a) = k^2 with a = pi^2 + k^2, nu = sqrt(Pr/Ra), kappa = 1/sqrt(Ra Pr)."""
    a, nu, kappa = math.pi**2 + k * k, math.sqrt(Pr / Ra), 1.0 / math.sqrt(Ra * Pr)
    return 0.5 * (-(nu + kappa) * a + math.sqrt(((nu - kappa) * a) ** 2 + 4.0 * k * k / a))


def test_critical_point_is_the_textbook_one():
    ra_c, k_c = critical_point()
    assert ra_c == pytest.approx(RA_C, rel=5e-5)       # 1707.76: 4 significant digits and more
    assert k_c == pytest.approx(K_C, rel=5e-4)         # 3.116


def test_width_two_box_admits_k_pi_within_a_hundredth_of_a_percent_of_the_layer():
    ra_c, _ = critical_point()
    ra_pi = critical_rayleigh(math.pi)
    assert 0.0 < (ra_pi - ra_c) / ra_c < 1e-4
    assert admitted_wavenumbers(2.0) == pytest.approx([math.pi, 2 * math.pi, 3 * math.pi, 4 * math.pi])
    ra, k = onset_rayleigh(2.0)
    assert (ra, k) == (pytest.approx(ra_pi, rel=1e-12), pytest.approx(math.pi))


def test_onset_picks_the_admitted_wavenumber_nearest_the_minimum():
    # a width-10 box admits k = pi at m = 5, beyond the first four (m = 4 gives 2.51, far below k_c)
    ra, k = onset_rayleigh(10.0)
    assert k == pytest.approx(math.pi)
    assert ra == pytest.approx(critical_rayleigh(math.pi), rel=1e-12)
    # a unit box admits nothing below 2 pi, where Ra is far above Ra_c
    ra, k = onset_rayleigh(1.0)
    assert k == pytest.approx(2 * math.pi)
    assert ra > 2 * RA_C


@pytest.mark.parametrize("Pr", [0.71, 7.0])
def test_growth_rate_changes_sign_at_the_neutral_curve(Pr):
    k = 3.117
    ra_k = critical_rayleigh(k)
    assert growth_rate(0.99 * ra_k, k, Pr) < 0.0 < growth_rate(1.01 * ra_k, k, Pr)
    viscous_rate = math.sqrt(Pr / ra_k) * (math.pi**2 + k * k)
    assert abs(growth_rate(ra_k, k, Pr)) < 1e-8 * viscous_rate       # ~3e-9 here, so also < 1e-6


def test_converged_in_the_number_of_points():
    assert critical_rayleigh(3.117, n=30) == pytest.approx(critical_rayleigh(3.117, n=50), rel=1e-8)
    assert growth_rate(3000.0, 3.117, 0.71, n=30) == pytest.approx(
        growth_rate(3000.0, 3.117, 0.71, n=50), rel=1e-8
    )


@pytest.mark.parametrize("k", [1.0, 2.0, math.pi / math.sqrt(2), 5.0, 8.0])
def test_free_plates_match_the_analytic_neutral_curve(k):
    assert critical_rayleigh(k, plates="free") == pytest.approx(free_rayleigh(k), rel=1e-9)


def test_free_plates_critical_point_is_analytic():
    ra_c, k_c = critical_point(plates="free")
    assert ra_c == pytest.approx(27 * math.pi**4 / 4, rel=1e-9)      # 657.511
    assert k_c == pytest.approx(math.pi / math.sqrt(2), rel=1e-4)


@pytest.mark.parametrize("Ra, k, "
                         "Pr", [(1000.0, 2.2, 0.71), (5000.0, 3.0, 7.0), (500.0, 2.2, 1.0), (1e5, 6.0, 0.1)])
def test_free_plates_growth_rate_is_analytic(Ra, k, Pr):
    # checks the free-fall scaling of both diffusivities, not only where sigma crosses zero
    assert growth_rate(Ra, k, Pr, plates="free") == pytest.approx(
        free_growth_rate(Ra, k, Pr), rel=1e-8, abs=1e-10
    )


def test_rejects_unknown_plates():
    with pytest.raises(ValueError, match="plates"):
        critical_rayleigh(3.0, plates="slippery")


@pytest.mark.parametrize("name, k_expect", [("benard2d_periodic", math.pi), ("benard3d_layer", math.pi)])
def test_periodic_case_files_admit_a_wavenumber_at_onset(name, k_expect):
    """The periodic Benard cases: the wavenumbers their boxes admit, |k| = 2 pi |(m/L_x, n/L_z)|,
    include pi (width 2; the 8 x 8 layer at (4, 0)), whose onset is within 0.01% of the layer's."""
    case = load(Path(__file__).resolve().parents[1] / "cases" / f"{name}.toml")
    axes = [a for a in (0, 2)[:case.dim - 1] if case.periodic[a]]
    assert axes, f"{name} has no periodic horizontal axis"
    ranges = [range(0, 9) for _ in axes]
    ks = {round(2 * math.pi * math.hypot(*(m / case.size[a] for m, a in zip(ms, axes))), 12)
          for ms in itertools.product(*ranges) if any(ms)}
    ra, k = min((critical_rayleigh(k), k) for k in ks if 2.0 < k < 4.5)
    assert k == pytest.approx(k_expect)
    assert ra == pytest.approx(RA_C, rel=1e-4)


@pytest.mark.slow
def test_the_square_box_onset_is_the_published_one():
    """The unit square heated from below, no-slip all round, adiabatic sides: the finite differences'
    Richardson limit against Ra_c = 2585.02 (Ouertatani et al. 2008), measured to 1.1e-5."""
    assert box_onset((1.0, 1.0), n=40) == pytest.approx(SQUARE_BELOW_ONSET, rel=1e-4)


@pytest.mark.slow
def test_the_cube_box_onset_converges_to_the_published_one():
    """The cube heated from below by the same finite differences on grids 8, 12, 16 (seconds): a
    monotone convergence study whose extrapolated onset holds Ra_c = 3389 (Puigjaner et al. 2004)
    within its uncertainty (measured 3414 +- 164)."""
    grids = (8, 12, 16)
    st = convergence.study([1 / n for n in grids], [onset_at((1.0, 1.0, 1.0), n, 3000.0) for n in grids])
    assert st["kind"] == "monotone" and convergence.agrees(st, CUBE_BELOW_ONSET), st


def test_the_square_box_rate_changes_sign_at_its_onset():
    assert box_growth_rate(0.98 * SQUARE_BELOW_ONSET, 0.71, n=20) < 0.0 < box_growth_rate(
        1.02 * SQUARE_BELOW_ONSET, 0.71, n=20)


def test_a_box_off_the_grid_is_refused():
    with pytest.raises(ValueError, match="size \\* n must be whole numbers"):
        box_onset((1.25, 1.0), n=10)
    with pytest.raises(ValueError, match="size is"):
        box_onset((1.0, 2.0), n=10)
