"""The steady-state test (mpsph.run.handlers): window means of every watched quantity, so that a run
whose Nu-bar has settled is not steady while a velocity or a wall's Nu it is compared by still
drifts; a checkpoint's history from a version with fewer columns is read with the new ones nan."""
import math

import numpy as np
import pytest

from mpsph.run.handlers import Monitor, drift, is_steady
from mpsph.setup.case import load


def test_window_means_not_the_noise_decide():
    noisy = [1.0 + 0.01 * (-1) ** k for k in range(30)]            # +-1% noise, no drift
    assert is_steady(noisy, 10, 1e-3)
    drifting = [1.0 + 1e-3 * k for k in range(30)]                  # 1% per window
    assert not is_steady(drifting, 10, 1e-3)
    assert not is_steady(noisy[:29], 10, 1e-3)                      # three whole windows first


def test_a_drift_the_noise_hides_passes_and_a_trend_does_not():
    rng = np.random.default_rng(3)
    noise = 0.01 * rng.standard_normal(30)                          # 1% noise: window means 0.3% apart
    d = drift(1.0 + noise, 10)
    assert max(abs(x) for x in d["diffs"]) > 1e-3                   # beyond the tolerance alone
    assert is_steady(1.0 + noise, 10, 1e-3)
    assert not is_steady(1.0 + noise + 1e-3 * np.arange(30), 10, 1e-3)   # 1% a window beside it


def test_a_quantity_its_noise_does_not_resolve_is_held_to_the_tolerance():
    # Nu - 1 of a Benard layer still conducting (a resolution-45 run stopped as steady at t = 8):
    # 9e-5 with 8% noise, growing 18% a window, inside twice the noise of a difference
    rng = np.random.default_rng(5)
    growing = 9e-5 * (1.0 + 0.018 * np.arange(30)) * (1.0 + 0.25 * rng.standard_normal(30))
    d = drift(growing, 10)
    assert d["window_stderr"] > 0.01 * d["mean"] and abs(d["diffs"][0]) < 2.0 * d["stderr"][0]
    assert not is_steady(growing, 10, 1e-4)
    # the rolls' Nu - 1, 0.27 known to 0.14%, flat: steady by its noise
    assert is_steady(0.27 * (1.0 + 0.0045 * rng.standard_normal(30)), 10, 1e-4)


@pytest.fixture
def monitor(case_path):
    m = Monitor(load(case_path("cavity2d"), ["run.steady_window=4", "run.steady_tol=1e-3"]), {})
    m.history = [(200 * k, 0.1 * k, 4.5) for k in range(12)]         # Nu-bar settled
    width = len(m.columns)
    m.rows = [[0.1 * k] + [4.5] * (width - 1) for k in range(12)]
    return m


def test_every_compared_quantity_must_be_steady(monitor):
    assert set(monitor.watched) >= {"nu_mean", "nu_hot", "nu_cold", "nu_hot_q", "nu_cold_q", "u_max", "v_max"}
    assert monitor.all_steady()
    k = monitor.columns.index("v_max")
    for i, r in enumerate(monitor.rows):
        r[k] = 60.0 + 0.1 * i                                       # v_max still rising
    assert not monitor.all_steady()
    w = monitor.window()
    assert w["v_max"]["mean"] == pytest.approx(60.0 + 0.1 * 9.5)
    assert w["v_max"]["spread"] == pytest.approx(0.15)
    assert w["v_max"]["drift"] == pytest.approx(0.4 / w["v_max"]["mean"])
    assert w["v_max"]["bound"] > 1e-3 and w["v_max"]["drift"] > w["v_max"]["bound"]
    assert w["monitored"] == {"mean": 4.5, "spread": 0.0, "stderr": 0.0, "drift": 0.0, "bound": 1e-3}


def test_rows_of_an_older_checkpoint_get_the_new_columns_as_nan(case_path):
    case = load(case_path("cavity2d"))
    m = Monitor(case, {"scene_history": [[0.0, 4.5, 4.4, 4.6]]})
    assert len(m.rows[0]) == len(m.columns) and m.rows[0][:4] == [0.0, 4.5, 4.4, 4.6]
    assert all(math.isnan(v) for v in m.rows[0][4:])
