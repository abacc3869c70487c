"""The stages' GPU kernels (mpsph.cuda_stages), without a GPU: each compiles to PTX for sm_80
and sm_90 (numba.cuda.compile_ptx, the `cuda` extra), and under numba-cuda's simulator each
launch leaves every array of its bundles as the stage's CPU loop does, to the bit, over a step
of a bi-phase case with walls and energy and of a case with the kick-drift-kick integrator's
continuity stage (the simulator runs the bodies as the CPU compiled them, so one form of each
checks the launches of all: a 3D case or the other surface force would compile the CPU loops
once more, minutes of a CI's two cores, for the same launches); the control, a launch that
leaves out the last item, differs."""
import json
import os
import subprocess
import sys

import numba
import pytest

from conftest import CASES, ROOT
from mpsph import scheme, stages
from mpsph.case import load
from mpsph.solver import Simulation
from mpsph.static import static

cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")
from numba import int64  # noqa: E402

from mpsph import cuda_stages  # noqa: E402

LOOPS = ("number_density", "walls", "interface", "curvature", "smooth_curvature", "continuity", "rates")


def test_every_stage_loop_has_an_item():
    """A CPU loop added to mpsph.scheme without an item would have no GPU kernel."""
    loops = sorted(n for n in dir(scheme) if isinstance(getattr(scheme, n), numba.core.registry.CPUDispatcher)
                   and getattr(scheme, n).targetoptions.get("parallel"))
    assert loops == sorted(LOOPS)
    assert all(cuda_stages.item_of(getattr(scheme, n)) is getattr(scheme, n + "_item") for n in LOOPS)


def _launch_types():
    """Per kernel, its CPU loop and the numba type of its Launch bundle for the droplet case
    (bi-phase, energy, walls; the model restricted as the solver restricts it for the stage),
    and the rates with the surface stress's form.  Every body (scheme.*_at) is in one of them."""
    sim = Simulation(load(CASES / "droplet2d.toml", ["geometry.resolution=16"]))
    P, L, _, O = sim.bundles()
    out = {}
    for st in [*sim.stages, stages.CONTINUITY]:
        if st.run.__name__ in LOOPS:
            M = scheme.restricted(sim.model, st.form)
            out[st.run.__name__] = (st.run, numba.typeof(cuda_stages.Launch(sim.fluid, P, L, M, O)))
            if st.run is scheme.rates:
                M = M._replace(surf_form=static(scheme.SURF_STRESS))
                out["rates, surface stress"] = (st.run, numba.typeof(cuda_stages.Launch(sim.fluid, P, L, M, O)))
    return out


KERNELS = _launch_types()


@pytest.mark.parametrize("cc", [(8, 0), (9, 0)], ids=["sm_80", "sm_90"])
@pytest.mark.parametrize("name", sorted(KERNELS))
def test_stage_kernel_compiles_to_ptx(name, cc):
    loop, launch_type = KERNELS[name]
    ptx = cuda.compile_ptx(cuda_stages.kernel_source(cuda_stages.item_of(loop)), (int64, launch_type), cc=cc)[0]
    assert f".target sm_{cc[0]}{cc[1]}" in ptx and ".entry" in ptx


SIMULATED = {
    "droplet2d": ("droplet2d", ["geometry.resolution=8"]),
    "benard2d_periodic": ("benard2d_periodic", ["geometry.resolution=8", "numerics.integrator=kdk",
                                                "numerics.density=continuity"]),
}


def _simulate(name, *extra):
    case, sets = SIMULATED[name]
    args = [sys.executable, str(ROOT / "tests" / "cuda_sim_driver.py"), str(CASES / f"{case}.toml"), "1",
            *(x for s in sets for x in ("--set", s)), *extra]
    r = subprocess.run(args, env=dict(os.environ, NUMBA_ENABLE_CUDASIM="1"), cwd=ROOT, stdin=subprocess.DEVNULL,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def simulated():
    return {name: _simulate(name) for name in SIMULATED}


def test_simulated_kernels_write_what_the_cpu_loops_write(simulated):
    for name, report in simulated.items():
        assert report, name
        for stage, entry in report.items():
            assert entry["launches"] > 0 and entry["differ"] == [], (name, stage, entry)
    seen = {st for report in simulated.values() for st in report}
    assert {"number density", "walls", "colour gradient", "curvature", "curvature average", "rates",
            "continuity"} <= seen


def test_a_launch_that_misses_an_item_differs():
    report = _simulate("benard2d_periodic", "--skip-last")
    for stage in ("number density", "rates", "continuity"):   # the last wall particle sees no fluid
        assert report[stage]["differ"], report
