"""The CPU loop of every stage: its item (`<stage>_item(k, items, P, L, M, O)`, in the stage's
module) run over `items` in parallel spans.

A loop runs its items in spans of SPAN, one serial loop per prange iteration, the item inlined
into it, as the GPU kernels inline it too.  Inlined into the prange loop itself, numba drops an
item's stores through the bundles (p, V, n_near left unwritten), as it does a body's
(docs/architecture.md); called per particle, the bundles passed each time made the run 2.4
times slower.  The spans compile without numba's reference counting (`_nrt=False`: they
allocate nothing), whose increments and decrements of every array taken from a bundle, per
item, made the run 1.3 times slower (the prange loops prune them).  The span index is cast to
int64: numba types a prange index as int64 before the loop becomes parallel and as uint64
after, and would compile every span for both (a span typed for another index fails to compile).

One span and one loop serve every stage: the stage is a compile-time number (a `static`), and
the span's implementation is chosen when it is typed, so each stage's loop compiles to its own
item alone, and is cached under its number.
"""
import numpy as np
from numba import prange, types
from numba.core.errors import TypingError
from numba.extending import overload

from mpsph.core.static import njit, static

SPAN = 64

# the stages' items in the order that numbers them: a number is part of a compiled loop's
# signature, kept in numba's cache, so it is fixed here rather than by the order of imports
ITEMS = ("number_density", "walls", "interface", "curvature", "smooth_curvature", "keep_average",
         "continuity", "rates", "shift_density")
_registered = {}


class Loop:
    """The CPU loop of the stage whose item is `item`: called as loop(items, P, L, M, O)."""

    def __init__(self, item):
        name = item.__name__.removesuffix("_item")
        if name not in ITEMS:
            raise ValueError(f"stage item {item.__name__}: {name!r} is not in mpsph.sph.loops.ITEMS {ITEMS}")
        _registered[name] = item
        self.item, self.__name__, self.which = item, name, static(ITEMS.index(name))

    def __call__(self, items, P, L, M, O):
        run(self.which, items, P, L, M, O)


@njit(inline="always", cache=True)
def spans(items):
    """The number of spans of SPAN that cover `items`."""
    return (items.shape[0] + SPAN - 1) // SPAN


def span(c, which, items, P, L, M, O):
    """Span c of the loop of stage `which` (numba types it through _span_of; not callable from
    Python)."""
    raise NotImplementedError("mpsph.sph.loops.span runs only inside a compiled loop")


@overload(span, jit_options={"_nrt": False, "error_model": "numpy"})
def _span_of(c, which, items, P, L, M, O):
    if c != types.int64:
        raise TypingError(f"a span's index is {c}, not int64: cast the prange index (np.int64(c)), "
                          "which numba types as uint64 once the loop is parallel, so that the span "
                          "compiles once")
    item = _registered[ITEMS[which.ndim - 1]]

    def run_span(c, which, items, P, L, M, O):
        for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
            item(k, items, P, L, M, O)
    return run_span


@njit(parallel=True, cache=True)
def run(which, items, P, L, M, O):
    """Stage `which` (a static: its number in ITEMS) at every particle of `items`."""
    for c in prange(spans(items)):
        span(np.int64(c), which, items, P, L, M, O)
