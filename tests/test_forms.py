"""The stage loops compile per form of the model (mpsph.core.static): a 2D scene carries no third
component, a scene without flow, energy or a second phase none of their arithmetic.  Read from
the optimised LLVM IR of each form's loops by its floating-point multiplications (compiled
afresh, since a loop loaded from numba's cache keeps no IR, and serially, which compiles in a
third of the time and specialises alike; the counts are kept per state of the sources by
tests/compile_memo.py): were the switches runtime values, every form would
compile to one function and the counts would be equal, as they were before the loops were
specialised.  The third component is one multiplication a pair, which LLVM's unrolling of the
pair loop (by 2 in 2D, not in 3D, with numba 0.68) would hide in the whole loop's count: that
test counts per copy of the pair loop's body, the blocks that call sqrt once a pair."""
import inspect
import re

import numba
import pytest
from compile_memo import memo
from conftest import CASES

from mpsph.setup.case import load
from mpsph.solver import stages
from mpsph.solver.simulation import Simulation
from mpsph.sph import loops, model, number_density, rates, walls

# scene -> (overrides that keep it small, the loops compared); the light loops where they show
# the switch (the walls for flow and energy), since each compiles afresh
FORMS = {
    "channel2d": (["geometry.resolution=30"], ("walls",)),                    # 2D, flow
    "conduction2d": ([], ("walls",)),                                         # 2D, energy
    "cavity2d": (["geometry.resolution=12", "numerics.kernel=quintic", "numerics.density=continuity"],
                 ("walls", "number_density")),                                # 2D, flow and energy
    "cavity3d": (["geometry.resolution=8", "numerics.kernel=quintic", "numerics.density=continuity"],
                 ("number_density",)),                                        # 3D, flow and energy
    "tgv2d": (["geometry.resolution=12"], ("rates",)),                        # 2D, flow, one phase
    "droplet2d": (["geometry.resolution=12"], ("rates",)),                    # 2D, flow, energy, two phases
}


LOOPS = {"walls": walls.walls, "number_density": number_density.number_density, "rates": rates.rates}


@pytest.fixture(scope="module")
def multiplications():
    """{(scene, loop): floating-point multiplications in the compiled loop of that scene's form}, each
    compiled once per state of the sources (tests/compile_memo.py)."""
    out = {}
    for name, (sets, compared) in FORMS.items():
        sim = Simulation(load(CASES / f"{name}.toml", sets))
        P, L, M, O = sim.bundles()
        for loop in compared:
            items = sim.walls if loop == "walls" else sim.fluid
            args = (LOOPS[loop].which, items, P, L, M, O)
            sig = tuple(numba.typeof(a) for a in args)
            pair = loop == "number_density"
            got = memo(["forms", name, loop, str(sig)], [__file__], lambda: _counted(sig, pair))
            out[name, loop] = got["fmul"]
            if loop == "number_density":
                out[name, "per pair"] = got["per pair"]
    return out


def _counted(sig, per_pair):
    """The multiplications of loops.run compiled afresh for `sig`: in all, and per pair (_per_pair)
    where asked."""
    fn = numba.njit(loops.run.py_func)
    fn.compile(sig)
    ir = fn.inspect_llvm(sig)
    return {"fmul": len(re.findall(r"\bfmul\b", ir)), "per pair": _per_pair(ir) if per_pair else None}


def _per_pair(ir):
    """Multiplications per evaluation of the number density's pair body: those of the basic
    blocks that call sqrt (the body's |r|, one a pair) over the calls."""
    blocks = re.split(r"\n(?=[\w.$-]+:)", ir)
    calls = [len(re.findall(r"call [^\n]*@llvm\.sqrt\.f64\(", b)) for b in blocks]
    assert sum(calls), "no sqrt in the loop: the count has nothing to go by"
    return sum(len(re.findall(r"\bfmul\b", b)) for b, c in zip(blocks, calls) if c) / sum(calls)


@pytest.mark.slow
def test_each_switch_removes_its_arithmetic(multiplications):
    m = multiplications
    assert m["channel2d", "walls"] < m["cavity2d", "walls"]        # no energy
    assert m["conduction2d", "walls"] < m["cavity2d", "walls"]     # no flow
    assert m["tgv2d", "rates"] < m["droplet2d", "rates"]           # no energy, one phase


def test_2d_loops_carry_no_third_component(multiplications):
    m = multiplications
    assert m["cavity2d", "per pair"] < m["cavity3d", "per pair"], m


def _statics_read(fn, seen=None):
    """The statics of the model (mpsph.sph.model.STATICS) that a compiled function's source reads, and
    those of every compiled function it calls, down the calls."""
    seen = set() if seen is None else seen
    seen.add(fn)
    src = inspect.getsource(fn.py_func)
    found = set(re.findall(r"value\(M\.(\w+)\)", src)) & set(model.STATICS)
    for name in set(re.findall(r"\b(\w+)\(", src)):
        callee = fn.py_func.__globals__.get(name)
        if isinstance(callee, numba.core.registry.CPUDispatcher) and callee not in seen:
            found |= _statics_read(callee, seen)
    return found


def test_every_stage_declares_the_statics_its_loop_reads(case_path):
    """A stage's loop is given the model with the statics outside its declared form set to 0
    (mpsph.sph.model.restricted), so one it reads undeclared would silently take the wrong branch: the
    loop, its item, its particle body and what they call may read only the declared ones.  The
    walls' set shows the scan finds what it looks for; the rates' surface form, read only in a
    function the rates' body calls, that it follows the calls."""
    found = {}
    for st in stages.for_case(load(case_path("droplet2d"))) + [stages.CONTINUITY]:
        found[st.name] = _statics_read(loops.run) | _statics_read(st.run.item)
        assert found[st.name] <= set(st.form), (st.name, found[st.name], st.form)
    assert found["walls"] == {"dim", "kernel", "flow", "energy", "biphase"}
    direct = {f for fn in (loops.run, rates.rates_item, rates.rates_at)
              for f in re.findall(r"value\(M\.(\w+)\)", inspect.getsource(fn.py_func))}
    assert "surf_form" in found["rates"] and "surf_form" not in direct


def _uncast(which, items, P, L, M, O):
    for c in numba.prange(loops.spans(items)):
        loops.span(c, which, items, P, L, M, O)


@pytest.mark.slow
def test_each_span_compiles_once_per_form():
    """numba types a prange index as int64 before the loop becomes parallel and as uint64 after:
    a span called with it would compile twice per form (the heaviest compile of a stage).  The
    loop casts it, and a span refuses any other index: a loop without the cast does not compile."""
    sim = Simulation(load(CASES / "tgv2d.toml", ["geometry.resolution=12"]))
    P, L, M, O = sim.bundles()
    M = model.restricted(M, stages.for_case(sim.case)[0].form)
    args = (number_density.number_density.which, sim.fluid, P, L, M, O)
    numba.njit(parallel=True)(loops.run.py_func)(*args)
    with pytest.raises(numba.core.errors.TypingError, match="not int64"):
        numba.njit(parallel=True)(_uncast)(*args)
