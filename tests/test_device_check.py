"""The device check (jobs/device_check.sh) runs here under numba-cuda's simulator at tiny sizes
(--tiny), every step of it, so that the script a GPU machine runs cannot rot: each step's result
is in OUT/device_check.json without an error, the CPU and the (simulated) GPU agree bitwise, as
two ranks and one do, and a step reads back twice."""
import json
import os
import subprocess

import pytest
from conftest import ROOT

pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")

STEPS = ("environment", "scene tgv2d r12", "host costs", "registers", "bitwise", "ranks", "fma",
         "warm compile", "host core")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("device_check")
    r = subprocess.run(
        [str(ROOT / "jobs" / "device_check.sh"), str(out), "--tiny"],
        cwd=ROOT,
        env=dict(os.environ, NUMBA_ENABLE_CUDASIM="1"),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert (out / "device_check.md").is_file()
    return json.loads((out / "device_check.json").read_text())


@pytest.mark.long
@pytest.mark.slow
def test_every_step_ran_without_an_error(results):
    assert list(results) == list(STEPS)
    assert {k: v for k, v in results.items() if "error" in v or "skipped" in v} == {}


@pytest.mark.long
@pytest.mark.slow
def test_the_backends_and_the_rank_counts_agree(results):
    assert set(results["bitwise"]) - {"step_seconds"} == {"tgv2d geometry.resolution=12"}
    assert results["bitwise"]["tgv2d geometry.resolution=12"] == "bitwise"
    assert results["ranks"]["2 ranks against 1"] == "bitwise"
    assert results["fma"]["difference after the steps"] == "bitwise"    # the simulator does not fuse


@pytest.mark.long
@pytest.mark.slow
def test_the_scene_figures_are_there(results):
    scene = results["scene tgv2d r12"]
    assert scene["particles"] > 0 and scene["per_step_s"] > 0 and scene["pair_interactions_per_s"] > 0
    # tgv2d's kick-drift-kick reads its reductions once a step (the midpoint rule twice)
    assert scene["per_step"]["reads"] == 1 and scene["per_step"]["allocations"] == 0
    assert "rates" in scene["parts_profiled_s"]
