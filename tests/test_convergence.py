"""Convergence studies (mpsph.validation.convergence, Celik et al. 2008): the order and the limit of a
sequence that converges as h^p are recovered, at a constant and at an uneven refinement ratio;
an oscillatory or a diverging sequence is reported as such and never agrees with anything."""
import pytest

from mpsph.validation.convergence import agrees, cells, observed_order, study


@pytest.mark.parametrize("h", [(0.02, 0.01, 0.005), (0.01, 0.015, 0.0275)], ids=["ratio 2", "uneven"])
@pytest.mark.parametrize("p", [1.0, 1.7, 2.0])
def test_a_power_law_gives_its_order_and_limit(h, p):
    phi = [8.8 + 3.0 * x**p for x in h]
    r = study(h, phi)
    assert r["kind"] == "monotone"
    assert r["order"] == pytest.approx(p, rel=1e-8)
    assert r["extrapolated"] == pytest.approx(8.8, rel=1e-10)
    assert r["h"] == sorted(h) and r["phi"][0] == pytest.approx(8.8 + 3.0 * min(h) ** p)
    # the uncertainty is the fine grid's GCI band: 1.25 times its distance to the limit
    assert r["uncertainty"] == pytest.approx(1.25 * (r["phi"][0] - 8.8), rel=1e-8)
    assert r["gci"] * r["phi"][0] == pytest.approx(r["uncertainty"], rel=1e-12)
    assert agrees(r, 8.8) and not agrees(r, 8.8 + 2 * r["uncertainty"])


def test_a_crossing_of_the_reference_is_convergence_away_from_it():
    # errors +0.74, -0.64, -0.82% at resolutions 20, 30, 40: the values settle below the reference
    r = study([1 / 20, 1 / 30, 1 / 40], [1.0074, 0.9936, 0.9918])
    assert r["kind"] == "monotone" and r["extrapolated"] < 0.992
    assert not agrees(r, 1.0)


def test_alternating_differences_are_oscillatory_and_never_agree():
    r = study([0.02, 0.01, 0.005], [1.01, 0.99, 1.005])
    assert r["kind"] == "oscillatory" and r["extrapolated"] is None
    assert not agrees(r, 1.0)


def test_a_growing_difference_is_divergent():
    r = study([0.02, 0.01, 0.005], [0.9962, 0.9925, 0.9923 - 0.01])  # the finest step larger
    assert r["kind"] == "divergent" and not agrees(r, 1.0)


def test_equal_finest_values_are_converged_not_nan():
    r = study([0.02, 0.01, 0.005], [1.02, 1.0, 1.0])
    assert r["kind"] == "converged" and r["extrapolated"] == 1.0 and agrees(r, 1.0) and not agrees(r, 1.01)


def test_bad_studies_are_refused():
    with pytest.raises(ValueError, match="three resolutions"):
        study([0.02, 0.01], [1.0, 1.1])
    with pytest.raises(ValueError, match="three distinct spacings"):
        study([0.02, 0.01, 0.01], [1.0, 1.1, 1.2])


def test_the_order_of_a_constant_ratio_is_the_closed_form():
    # e32/e21 = 4 at r = 2: p = 2
    assert observed_order((1.0, 2.0, 4.0), (1.0, 2.0, 6.0)) == pytest.approx(2.0)


def test_a_reports_cells_say_what_the_study_found():
    good = study([0.02, 0.01, 0.005], [8.8 + 3.0 * x**2 for x in (0.02, 0.01, 0.005)])
    kind, order, value, verdict = cells(good, 8.8)
    assert (kind, order, verdict) == ("monotone", "2.00", "yes") and value.startswith("8.8 ± ")
    assert cells(good, 9.0)[3] == "no"
    assert cells(study([0.02, 0.01, 0.005], [1.0, 0.9, 1.05]), 1.0) == ["oscillatory", "—", "—", "no"]


def test_an_order_too_low_to_trust_agrees_with_nothing():
    # the oscillating drop's periods over R/dx 7.5, 15, 30: differences shrinking by 0.88, p = 0.18,
    # a band 0.71 wide around 0.44 that holds the reference 1.0
    r = study([1 / 15, 1 / 30, 1 / 60], [1.1638, 1.0765, 0.9996])
    assert r["kind"] == "monotone" and r["order"] == pytest.approx(0.18, abs=0.01)
    assert abs(1.0 - r["extrapolated"]) <= r["uncertainty"]
    assert not agrees(r, 1.0)
    assert cells(r, 1.0)[3] == "no (p < 0.5)"

