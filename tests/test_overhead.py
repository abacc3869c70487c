"""What the CUDA backend asks of its device in a step and in a rebuild, counted under numba-cuda's
simulator (tests/overhead_driver.py; mpsph.gpu.stages.COUNTS): the host's work per step (kernel
launches, device allocations, copies to the device, blocking reads back, waits for the device)
sets the time a step takes at 1e5 particles more than the arithmetic does, so each count has a
ceiling here, which a change that adds to it must raise on purpose.

A step allocates nothing and copies nothing to the device; with the midpoint rule it reads back
twice (the dt limits' speed and acceleration, then the stability flag with the next step's skin
test, each pair in one read), with kick-drift-kick once (the four together: the next step's dt
needs no new rates); it waits for the device only where MPI reads a device buffer (none on one
rank) unless the run profiles (run.profile).  A rebuild reads back the counts that size its arrays,
those of the selections that do not depend on each other together (every ghost link's, the
fluid's and the walls'), and makes its rows as new arrays; its ceilings are what it does now."""
import json
import os
import subprocess
import sys

import pytest
from conftest import CASES, ROOT

pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")

# a periodic 2D scene (its images are copied on the device) on each integrator (a scene with walls
# and two phases counts as this one does, and takes the simulator a minute more); skin 1 dx, so that
# a few steps pass without a rebuild
SCENES = {"tgv2d": ("tgv2d", ["geometry.resolution=12", "numerics.integrator=midpoint",
                             "numerics.density=continuity"]),
          "tgv2d kdk": ("tgv2d", ["geometry.resolution=12", "numerics.integrator=kdk",
                                  "numerics.density=continuity"])}
READS = {"tgv2d": 2, "tgv2d kdk": 1}
STEP = {"launches": 40, "allocations": 0, "uploads": 0, "reads": 2, "waits": 0}
REBUILD = {"launches": 165, "allocations": 136, "uploads": 12, "reads": 10, "waits": 1}


@pytest.fixture(scope="module")
def counted():
    spec = [[str(CASES / f"{case}.toml"), 3, [*sets, "numerics.skin=1.0"]] for case, sets in SCENES.values()]
    r = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "overhead_driver.py"), json.dumps(spec)],
        cwd=ROOT,
        env=dict(os.environ, NUMBA_ENABLE_CUDASIM="1"),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return dict(zip(SCENES, json.loads(r.stdout.strip().splitlines()[-1])))


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.slow
def test_a_step_stays_within_its_counts(counted, name):
    got = counted[name]["step"]
    assert {k: v for k, v in got.items() if v > STEP[k]} == {}, got


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.slow
def test_a_rebuild_stays_within_its_counts(counted, name):
    got = counted[name]["rebuild"]
    assert {k: v for k, v in got.items() if v > REBUILD[k]} == {}, got


@pytest.mark.slow
def test_a_step_reads_its_reductions_together(counted):
    """Its four reductions in two reads, or one with kick-drift-kick (one at a time, they took four)."""
    assert {name: c["step"]["reads"] for name, c in counted.items()} == READS
