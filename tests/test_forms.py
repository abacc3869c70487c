"""The stage loops compile per form of the model (mpsph.static): a 2D scene carries no third
component and a single-phase isothermal one no interface or energy arithmetic.  Read from the
optimised LLVM IR of each form's loops (compiled afresh: a loop loaded from numba's cache keeps
no IR), by its floating-point multiplications: were the
switches runtime values, every form would compile to one function and the counts would be equal
(as they were before the loops were specialised: 97 in every scene's rates)."""
import re

import numba
import pytest

from conftest import CASES
from mpsph import scheme
from mpsph.case import load
from mpsph.solver import Simulation

FORMS = {  # scene -> (overrides that keep it small, the loops compared)
    "tgv2d": (["geometry.resolution=12"], ("rates",)),                        # 2D, flow only, one phase
    "cavity2d": (["geometry.resolution=12"], ("number_density", "rates")),   # 2D, flow and energy
    "droplet2d": (["geometry.resolution=12"], ("rates",)),                    # 2D, flow, energy, two phases
    "cavity3d": (["geometry.resolution=8"], ("number_density", "rates")),    # 3D, flow and energy
}


@pytest.fixture(scope="module")
def multiplications():
    """{(scene, loop): floating-point multiplications in the compiled loop of that scene's form}."""
    out = {}
    for name, (sets, loops) in FORMS.items():
        sim = Simulation(load(CASES / f"{name}.toml", sets))
        sim.evaluate()
        P, L, M, O = sim.bundles()
        for loop in loops:
            args = (sim.fluid, P, L, M, O) if loop == "rates" else (sim.fluid, P, L, M)
            fn = numba.njit(parallel=True)(getattr(scheme, loop).py_func)
            sig = tuple(numba.typeof(a) for a in args)
            fn.compile(sig)
            ir = fn.inspect_llvm(sig)
            out[name, loop] = len(re.findall(r"\bfmul\b", ir))
    return out


def test_each_switch_removes_its_arithmetic(multiplications):
    m = multiplications
    assert m["tgv2d", "rates"] < m["cavity2d", "rates"] < m["droplet2d", "rates"]


def test_2d_loops_carry_no_third_component(multiplications):
    m = multiplications
    assert m["cavity2d", "number_density"] < m["cavity3d", "number_density"]
    assert m["cavity2d", "rates"] < m["cavity3d", "rates"]
