"""The CUDA path's guard, without a GPU: every kernel that a run of any case file in cases/ launches
(tests/kernel_types.py: the stages in the forms the case uses, the step's updates and reductions,
the halo's row copies, the neighbour build, a rebuild's decisions; 2D and 3D) compiles to PTX for
sm_80 and sm_90 (numba-cuda's compiler needs no GPU), and the PTX rounds as the CPU does: no
fused multiply-add (NVVM fuses unless cuda_stages' compile hook tells it not to) and no call to
a libdevice function, whose rounding may differ from the CPU's library.  So a case file added to
cases/ is covered as it is.  The controls show that each check can fail: the hook switched to
contraction (numerics.gpu_fma) gives fused multiply-adds, a power r ** (1/7) calls libdevice's
pow, and a body that calls a function with no CUDA implementation does not compile."""
import math
import re

import numba
import pytest
from conftest import CASES

cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")
import kernel_types  # noqa: E402
from compile_memo import memo  # noqa: E402
from numba.cuda import compiler  # noqa: E402

from mpsph.gpu import stages as cuda_stages  # noqa: E402
from mpsph.setup.case import CaseError, load  # noqa: E402
from mpsph.solver.simulation import Simulation  # noqa: E402
from mpsph.sph import eos, loops  # noqa: E402

CCS = ((8, 0), (9, 0))
# forms no case file uses but a user may set: the rates with the surface stress, the continuity pass
# of kick-drift-kick with the stage of the density that follows the transport shift
VARIANTS = {"droplet2d.toml": ["numerics.surface_force=stress"],
            "cavity2d.toml": ["numerics.integrator=kdk", "numerics.density=continuity_shift"]}


def _sim(path, sets=()):
    """A small Simulation of the case at `path`: the coarsest of a few resolutions it accepts, else its
    own."""
    for res in (8, 12, 16, 24, 32):
        try:
            return Simulation(load(path, [f"geometry.resolution={res}", *sets]))
        except CaseError:
            continue
    return Simulation(load(path, list(sets)))


def _kernels():
    """(kernel name, signature) -> (its Python function, the signature, the first case that launches it)."""
    found = {}
    runs = [(p, ()) for p in sorted(CASES.glob("*.toml"))]
    runs += [(CASES / name, sets) for name, sets in VARIANTS.items()]
    for path, sets in runs:
        for name, (fn, sig) in kernel_types.of(_sim(path, sets)).items():
            found.setdefault((name, str(sig)), (fn, sig, path.stem + "".join(f" {s}" for s in sets)))
    return found


KERNELS = _kernels()


def _compiled(fn, sig, device=False):
    """The kernel's (or device function's) code library, typed and lowered once, its PTX for each
    target made from it (numba-cuda's compile_ptx does both for one target: the typing is most of
    the time)."""
    return compiler._compile_pyfunc_with_fixup(fn, sig, device=device, cc=CCS[-1], abi="numba")[0]


# libdevice's functions that are exact (or correctly rounded, as IEEE's square root is) on any
# hardware: the CPU's give the same bits
EXACT = {"__nv_fabs", "__nv_fmax", "__nv_fmin", "__nv_sqrt", "__nv_floor", "__nv_isfinited"}


def libdevice_calls(lib):
    """The libdevice functions the LLVM IR calls (they are inlined into the PTX, so looked for
    here) that may round otherwise than the CPU's library."""
    return sorted(set(re.findall(r"call [^(]*@\"?(__nv_\w+)", lib.get_llvm_str())) - EXACT)


def facts(lib, cc):
    """What the checks read from the kernel's PTX for `cc`: its targets, entries and fused
    multiply-adds."""
    ptx = lib.get_asm_str(cc=cc)
    return {"targets": re.findall(r"\.target (\w+)", ptx), "entries": ptx.count(".entry"),
            "fma": ptx.count("fma.rn.f64")}


def defects(found, calls, cc):
    """What makes the kernel's PTX for `cc` round otherwise than the CPU: fused multiply-adds, and
    calls to libdevice (`found`: facts(); `calls`: libdevice_calls())."""
    assert f"sm_{cc[0]}{cc[1]}" in found["targets"] and found["entries"]
    return ([f"{found['fma']} fma.rn.f64"] if found["fma"] else []) + calls


def defects_of(lib, cc):
    return defects(facts(lib, cc), libdevice_calls(lib), cc)


def kernel_facts(key):
    """facts() for every target and libdevice_calls() of the kernel KERNELS[key], compiled once per
    state of the sources (tests/compile_memo.py)."""
    fn, sig, _ = KERNELS[key]

    def make():
        lib = _compiled(fn, sig)
        return {"ptx": {f"{a}{b}": facts(lib, (a, b)) for a, b in CCS}, "calls": libdevice_calls(lib)}
    return memo(["ptx", *key, fn.__module__, fn.__qualname__], [__file__, kernel_types.__file__], make)


@pytest.mark.parametrize("key", sorted(KERNELS), ids=[f"{k[0]} [{v[2]}]" for k, v in sorted(KERNELS.items())])
@pytest.mark.slow
def test_every_kernel_compiles_without_contraction(key):
    got = kernel_facts(key)
    found = {f"sm_{a}{b}": defects(got["ptx"][f"{a}{b}"], got["calls"], (a, b)) for a, b in CCS}
    assert found == {f"sm_{a}{b}": [] for a, b in CCS}


def test_the_cases_cover_2d_and_3d_and_every_stage():
    names = {k[0] for k in KERNELS}
    assert {f"stage {n}" for n in loops.ITEMS} <= names, names
    assert len([sig for (name, sig) in KERNELS if name == "pairs, list"]) == 2, "the 2D and the 3D build"


@pytest.mark.slow
def test_contraction_on_fuses_multiply_adds(monkeypatch):
    """numerics.gpu_fma: a kernel of the step's updates (x0 + dt v and the like, the cheapest to
    compile of those with multiply-adds) with the hook's contraction on."""
    fn, sig, _ = next(v for k, v in sorted(KERNELS.items()) if k[0] == "updates")
    monkeypatch.setattr(cuda_stages, "CONTRACT", True)
    assert "fma.rn.f64" in defects_of(_compiled(fn, sig), CCS[-1])[0]


def _pow7(r):
    return r ** (1.0 / 7.0)


def _root7(r):
    return eos.root7(r)


@pytest.mark.parametrize("fn, calls", [(_pow7, ["__nv_pow"]), (_root7, [])], ids=["pow", "root7"])
def test_a_library_power_is_found_and_the_schemes_root_is_not(fn, calls):
    assert libdevice_calls(_compiled(fn, (numba.float64,), device=True)) == calls


def _cpu_only(x):
    return math.fsum((x, x))


def test_a_body_calling_a_cpu_only_function_does_not_compile():
    with pytest.raises(Exception, match="Unknown attribute 'fsum'"):   # numba-cuda's TypingError
        cuda.compile_ptx(_cpu_only, (numba.float64,), device=True, cc=(9, 0))
