"""The selection of docs/validation/pareto.md (mpsph.validation.selection): a method reaches an
error level only where its signed error keeps one sign and shrinks through two finer resolutions,
or converges to within the level; the cheapest is by force evaluations x particles, whatever the
wall times of runs made beside other work."""
import pytest

from mpsph.validation.selection import band, cheapest, reached_at, replaces


def runs(method, errors, cost_per_res=lambda r: r * r, wall=None):
    return [{"method": method, "resolution": r, "error": e, "bar": 0.0, "cost": cost_per_res(r),
             "wall": (wall or {}).get(r, r * r / 100.0)} for r, e in errors.items()]


def test_a_crossing_of_zero_is_not_a_resolution_that_reaches_the_level():
    # the Ra 1e4 cavity's midpoint-Wendland errors: +0.74, -0.64, -0.82% at resolutions 20, 30, 40
    errors = {20: (0.0074, 0.0), 30: (-0.0064, 0.0), 40: (-0.0082, 0.0)}
    assert reached_at(errors, 0.01) == 30           # settled on the side it converges to, below 1%
    assert reached_at(errors, 0.0025) is None


def test_one_sign_and_shrinking_through_two_finer_resolutions():
    errors = {20: (0.03, 0.0), 30: (0.008, 0.0), 40: (0.0045, 0.0), 60: (0.002, 0.0)}
    assert reached_at(errors, 0.01) == 30
    # only the finest below the level: nothing finer confirms it, and the study's band is wider
    assert reached_at({20: (0.03, 0.0), 30: (0.02, 0.0), 40: (0.0095, 0.0)}, 0.01) is None


def test_an_error_bar_counts_against_the_level():
    errors = {20: (0.008, 0.003), 30: (0.004, 0.0), 40: (0.002, 0.0), 60: (0.001, 0.0)}
    assert reached_at(errors, 0.01) == 30


def test_a_method_converging_to_within_the_level_reaches_it_at_its_finest_resolutions():
    # 1.2, 0.6, 0.4%: monotone toward about 0.3% (+- 0.1%), within 1%
    assert reached_at({20: (0.012, 0.0), 30: (0.006, 0.0), 40: (0.004, 0.0)}, 0.01) == 30


def test_the_selection_takes_neither_a_crossing_nor_a_load_inflated_time():
    crossing = runs("crossing", {20: 0.0074, 30: -0.0064, 40: -0.0082})
    # converged, and cheaper by force evaluations at resolution 30 than at 40, though its run at
    # 30 was made beside other work: 70.6 s against 38.7 s at 40
    loaded = runs("loaded", {20: 0.02, 30: 0.009, 40: 0.006, 60: 0.003}, cost_per_res=lambda r: r * r / 4,
                  wall={30: 70.6, 40: 38.7})
    best = cheapest(crossing + loaded, 0.01)
    assert (best["method"], best["resolution"]) == ("loaded", 30)
    # alone, the crossing method is taken only where it has settled on one side
    assert cheapest(crossing, 0.01)["resolution"] == 30


def test_a_method_that_stopped_or_failed_takes_no_part():
    good = runs("good", {20: 0.02, 30: 0.009, 40: 0.006, 60: 0.003})
    stopped = runs("stopped", {20: 0.005, 30: 0.004, 40: 0.003}, cost_per_res=lambda r: 1.0)
    failed = runs("failed", {10: 1.9, 20: 0.005, 30: 0.004, 40: 0.003}, cost_per_res=lambda r: 1.0)
    assert cheapest(good + stopped + failed, 0.01, left_out={"stopped"})["method"] == "good"
    assert cheapest(stopped, 0.01, left_out={"stopped"}) is None


@pytest.mark.parametrize("level", [0.01, 0.0025])
def test_nothing_reaches_a_level_no_run_is_within(level):
    assert reached_at({20: (0.05, 0.0), 30: (0.04, 0.0), 40: (0.03, 0.0)}, level) is None


def points_of(errors, cost=1.0, stopped=()):
    return [{"resolution": r, "error": e, "bar": 0.0, "cost": cost * r * r, "stopped": r in stopped}
            for r, e in errors.items()]


def test_the_band_is_the_converged_error_or_the_worse_of_the_two_finest():
    # 3, 1.5, 0.75%: first order toward zero, the finest's GCI band 1.25 x 0.75%
    assert band({20: (0.03, 0.0), 40: (0.015, 0.0), 80: (0.0075, 0.0)}) == pytest.approx(0.009375)
    # a crossing that goes on swinging (+, -, +): no convergence shown, the worse of the two finest
    assert band({20: (0.005, 0.0), 30: (-0.003, 0.0), 40: (0.002, 0.001)}) == pytest.approx(0.003)
    assert band({20: (0.01, 0.0)}) is None


def test_a_default_changes_only_for_a_method_as_accurate_in_every_scene_and_cheaper():
    default = {"a": points_of({20: 0.03, 40: 0.015, 80: 0.0075}),
               "b": points_of({20: 0.02, 30: 0.01, 40: 0.006})}
    better = {"a": points_of({20: 0.02, 40: 0.008, 80: 0.004}, cost=0.5),
              "b": points_of({20: 0.01, 30: 0.005, 40: 0.003}, cost=0.5)}
    assert replaces(better, default) == (True, [])
    # as accurate in one scene, not in the other
    mixed = {"a": better["a"], "b": points_of({20: 0.03, 30: 0.02, 40: 0.015}, cost=0.5)}
    ok, why = replaces(mixed, default)
    assert not ok and why == ["b: less accurate at resolution 20 (+3.00% against +2.00%), 30 (+2.00% against "
                              "+1.00%), 40 (+1.50% against +0.60%)"]
    # as dear and more accurate: the background pressure of 30 P0 against 15 on Taylor-Green
    assert replaces({k: points_of({p["resolution"]: p["error"] for p in v}) for k, v in better.items()},
                    default) == (True, [])
    # as dear and as accurate, or dearer
    ok, why = replaces(default, default)
    assert not ok and why == ["a: neither cheaper nor more accurate at every resolution",
                              "b: neither cheaper nor more accurate at every resolution"]
    ok, why = replaces({k: points_of({p["resolution"]: p["error"] for p in v}, cost=2.0)
                        for k, v in better.items()}, default)
    assert not ok and why == ["a: dearer at resolution 20, 40, 80", "b: dearer at resolution 20, 30, 40"]
    # a run that went unstable at a resolution the default completed
    stopped = {"a": points_of({20: 0.02, 40: 0.008, 80: 0.004}, cost=0.5, stopped={80}), "b": better["b"]}
    assert replaces(stopped, default) == (False, ["a: not completed at resolution 80"])


def test_the_same_errors_for_less_cost_replace_the_default_and_a_noisier_one_does_not():
    # the midpoint rule and kick-drift-kick on the oscillating drop: +15.38, +8.09, +3.99% and
    # +15.37, +8.14, +3.99%
    default = {"a": points_of({20: 0.1538, 30: 0.0809, 40: 0.0399})}
    same = {"a": points_of({20: 0.1537, 30: 0.0814, 40: 0.0399}, cost=0.5)}
    assert replaces(same, default) == (True, [])
    # a smaller mean error that rings by more than the default's error (the static drop's jump
    # with the summation density: bars of 9 to 11%) is no better
    noisy = {"a": [dict(p, bar=0.09) for p in points_of({20: 0.01, 30: 0.01, 40: 0.01}, cost=0.5)]}
    assert not replaces(noisy, default)[0]


def test_a_default_that_crosses_zero_is_held_to_its_error_at_the_crossing():
    default = {"a": points_of({20: 0.03, 40: 0.015, 80: -0.0003})}
    converging = {"a": points_of({20: 0.02, 40: 0.008, 80: 0.004}, cost=0.5)}
    assert replaces(converging, default) == (
        False, ["a: less accurate at resolution 80 (+0.40% against -0.03%)"])
