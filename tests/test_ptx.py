"""The CUDA path's guard, without a GPU: the target-neutral helpers the stages' particle bodies
are built from compile as CUDA device functions to PTX for sm_80 and sm_90 (numba.cuda.compile_ptx
needs numba-cuda, the `cuda` extra that `make test` installs, and no GPU); the bodies themselves
compile inside the stages' kernels (tests/test_cuda_stages.py).  A body that calls a function with no
CUDA implementation (math.fsum) must not compile: the control shows that the test can fail.
(An array allocation or a dict fails too, but once numba has compiled for the CPU in the same
process its error is the missing CUDA driver, which makes no control.)"""
import math

import numba
import pytest

from mpsph import kernels, scheme, static

cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")
from numba import float64, int64  # noqa: E402

ARRAY2 = float64[:, :]

# name -> (function, argument types)
DEVICE_BODIES = {
    "kernels.w": (kernels.w, (int64, float64, float64)),
    "kernels.dwdq": (kernels.dwdq, (int64, float64, float64)),
    "kernels.f": (kernels.f, (int64, float64, float64, float64)),
    "scheme.eos": (scheme.eos, (float64, float64, float64)),
    "scheme.eos_inverse": (scheme.eos_inverse, (float64, float64, float64)),
    "scheme.comp": (scheme.comp, (ARRAY2, int64, int64, int64)),
    "scheme.separation": (scheme.separation, (ARRAY2, float64, float64, float64, int64, int64)),
    "static.value": (static.value, (numba.typeof(static.static(3)),)),
    "scheme.trace_solve2": (scheme.trace_solve2, (float64,) * 8),
    "scheme.trace_solve3": (scheme.trace_solve3, (float64,) * 18),
    "scheme.gradient_factors": (scheme.gradient_factors, (int64, float64, float64, float64, float64)),
}


def _ptx(fn, types, cc):
    # the jitted helpers are compiled from their Python source, as the CUDA backend will
    return cuda.compile_ptx(getattr(fn, "py_func", fn), types, device=True, cc=cc)[0]


@pytest.mark.parametrize("cc", [(8, 0), (9, 0)], ids=["sm_80", "sm_90"])
@pytest.mark.parametrize("name", sorted(DEVICE_BODIES))
def test_device_body_compiles_to_ptx(name, cc):
    fn, types = DEVICE_BODIES[name]
    ptx = _ptx(fn, types, cc)
    assert f".target sm_{cc[0]}{cc[1]}" in ptx and ".func" in ptx


def _cpu_only(x):
    return math.fsum((x, x))


def test_a_body_calling_a_cpu_only_function_does_not_compile():
    with pytest.raises(Exception, match="Unknown attribute 'fsum'"):   # numba-cuda's TypingError
        _ptx(_cpu_only, (float64,), (9, 0))
