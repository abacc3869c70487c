"""The stages' GPU kernels and the step's update kernel (mpsph.cuda_stages), without a GPU: each
compiles to PTX for sm_80 and sm_90 (numba.cuda.compile_ptx, the `cuda` extra).  What the kernels compute, run under
numba-cuda's simulator, is tested by tests/test_backends.py: whole runs of every scene on the
CUDA backend, bitwise those of the CPU backend."""
import numba
import pytest

from conftest import CASES
from mpsph import scheme, stages, updates
from mpsph.case import load
from mpsph.solver import Simulation
from mpsph.static import static

cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")
from numba import int64  # noqa: E402

from mpsph import cuda_stages  # noqa: E402

LOOPS = ("number_density", "walls", "interface", "curvature", "smooth_curvature", "keep_average", "continuity",
         "rates")


def test_every_stage_loop_has_an_item():
    """A CPU loop added to mpsph.scheme without an item would have no GPU kernel."""
    loops = sorted(n for n in dir(scheme) if isinstance(getattr(scheme, n), numba.core.registry.CPUDispatcher)
                   and getattr(scheme, n).targetoptions.get("parallel"))
    assert loops == sorted(LOOPS)
    assert all(cuda_stages.item_of(getattr(scheme, n)) is getattr(scheme, n + "_item") for n in LOOPS)


def _launch_types(sim):
    """Per kernel, its CPU loop and the numba type of its Launch bundle for the droplet case
    (bi-phase, energy, walls; the model restricted as the solver restricts it for the stage),
    and the rates with the surface stress's form.  Every body (scheme.*_at) is in one of them."""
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


SIM = Simulation(load(CASES / "droplet2d.toml", ["geometry.resolution=16"]))
KERNELS = _launch_types(SIM)


@pytest.mark.parametrize("cc", [(8, 0), (9, 0)], ids=["sm_80", "sm_90"])
@pytest.mark.parametrize("name", sorted(KERNELS))
def test_stage_kernel_compiles_to_ptx(name, cc):
    loop, launch_type = KERNELS[name]
    ptx = cuda.compile_ptx(cuda_stages.kernel_source(cuda_stages.item_of(loop)), (int64, launch_type), cc=cc)[0]
    assert f".target sm_{cc[0]}{cc[1]}" in ptx and ".entry" in ptx


@pytest.mark.parametrize("cc", [(8, 0), (9, 0)], ids=["sm_80", "sm_90"])
def test_update_kernel_compiles_to_ptx(cc):
    """Every update of mpsph.updates (the integrator's, the reductions' values) in one kernel."""
    launch = cuda_stages.Update(SIM.fluid, SIM.update_arrays(), SIM._factors(0.5, 0.25))
    ptx = cuda.compile_ptx(cuda_stages.update_source(), (int64, int64, numba.typeof(launch)), cc=cc)[0]
    assert f".target sm_{cc[0]}{cc[1]}" in ptx and ".entry" in ptx


@pytest.mark.parametrize("cc", [(8, 0), (9, 0)], ids=["sm_80", "sm_90"])
@pytest.mark.parametrize("dst, src", [("float64", "float64"), ("float64", "int8"), ("int8", "float64")],
                         ids=["copy", "pack an int8 field", "place an int8 field"])
def test_halo_row_kernel_compiles_to_ptx(cc, dst, src):
    """The halo's copies and a rebuild's moves on the device (cuda_stages.copy_rows), gathering and
    shifting, between fields and packed float64 blocks."""
    a = SIM.p.x
    rows = numba.typeof(cuda_stages.Rows(a.astype(dst), a.astype(src), SIM.fluid, a))
    ptx = cuda.compile_ptx(cuda_stages._rows.py_func, (int64, rows, int64, int64, int64, int64, numba.boolean,
                                                      numba.boolean), cc=cc)[0]
    assert f".target sm_{cc[0]}{cc[1]}" in ptx and ".entry" in ptx


@pytest.mark.parametrize("cc", [(8, 0), (9, 0)], ids=["sm_80", "sm_90"])
@pytest.mark.parametrize("dtype", ["float64", "int64", "int8"])
def test_zero_kernel_compiles_to_ptx(cc, dtype):
    """cuda_stages.device_zeros: the rates' ghost rows of a rebuild, the neighbour build's counters."""
    ptx = cuda.compile_ptx(cuda_stages._zero.py_func, (int64, numba.types.Array(getattr(numba, dtype), 1, "C")),
                           cc=cc)[0]
    assert f".target sm_{cc[0]}{cc[1]}" in ptx and ".entry" in ptx
