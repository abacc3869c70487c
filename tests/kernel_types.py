"""Every CUDA kernel a case launches, with the numba types of its arguments, taken from a
Simulation of that case on the CPU (the arrays the CUDA backend copies to the device have the
host arrays' types): the stages its integrator runs, each with the model restricted to its form
as the solver restricts it; the step's updates and reductions; the halo's row copies of every
field's type; the neighbour build and a rebuild's decisions in the case's dimension.  The PTX
tests compile each of them (tests/test_ptx.py), so that a new case file is covered as it is."""
import numba
import numpy as np
from numba import int64

from mpsph.core import neighbours
from mpsph.core.particles import FIELDS
from mpsph.core.static import static
from mpsph.gpu import neighbours as cn
from mpsph.gpu import rebuild as cr
from mpsph.gpu import stages as cs
from mpsph.solver import stages
from mpsph.sph import model

ty = numba.typeof


def _stages(sim):
    P, L, _, O = sim.bundles()
    items = {"fluid": sim.fluid, "walls": sim.walls}
    used = list(sim.stages)
    if sim.case.model.numerics.integrator == "kdk" and not sim.model.summation:
        used.append(stages.CONTINUITY)
    out = {}
    for st in used:
        M = model.restricted(sim.model, st.form)
        out[f"stage {st.run.__name__}"] = (
            cs.kernel_source(st.run.item),
            (int64, ty(cs.Launch(items[st.items], P, L, M, O))),
        )
    return out


def _updates(sim):
    U = cs.Update(sim.fluid, sim.update_arrays(), sim._factors(0.5, 0.25))
    return {"updates": (cs.update_source(), (int64, int64, ty(U))),
            "reductions": (cs.reduce_source(), (int64, int64, int64, ty(U), ty(np.zeros(2 * cs.SLOTS))))}


def _rows(sim):
    """copy_rows between every field's type and itself (a rebuild's moves) and the packed float64
    blocks (a halo's sends and receipts), gathering, reflecting and shifting; and the zeros of each type."""
    x, out = sim.p.x, {}
    flags = (int64, int64, int64, int64, numba.boolean, numba.boolean, numba.boolean)
    for dtype in sorted({np.dtype(t).name for t, _ in FIELDS.values()} | {"int64"}):
        a = x.astype(dtype)
        for dst, src in [(a, a)] + ([(x, a), (a, x)] if dtype != "float64" else []):
            rows = ty(cs.Rows(dst, src, sim.fluid, x, x))
            out[f"rows {dst.dtype} <- {src.dtype}"] = (cs._rows.py_func, (int64, rows, *flags))
        out[f"zeros {dtype}"] = (cs._zero.py_func, (int64, ty(a[:, 0].copy())))
        images = ty(cs.Images((a, a[:, :1].copy()), sim.fluid, x, x, (True, False)))
        out[f"images {dtype}"] = (cs._images.py_func, (int64, int64, int64, numba.boolean, images))
    return out


def _build(sim):
    """The neighbour build's and a rebuild's kernels at the case's dimension."""
    p, i64 = sim.p, int64
    cc = p.x.astype("int64")
    col, xs = p.gid, np.ascontiguousarray(p.x.T)
    S = cn.Sort(p.x, p.gid, p.kind, cc, col, col, col, col, col, col, col, col, col, xs, xs)
    C = neighbours.Cells(p.x, p.kind, cc, col, col, xs, col, col, xs, col, col, 1.0, static(sim.dim))
    return {
        "locate": (cn._locate.py_func, (i64, ty(cn.Locate(p.x, p.x[0], 1.0, col, cc, col, col)))),
        "count": (cn._count.py_func, (i64, ty(S))),
        "place": (cn._place.py_func, (i64, ty(S))),
        "sort_cells": (cn._sort_cells.py_func, (i64, ty(S))),
        "gather": (cn._gather.py_func, (i64, i64, ty(S))),
        "chunk_sums": (cn._chunk_sums.py_func, (i64, ty(cn.Scan(col, col)))),
        "chunk_scan": (cn._chunk_scan.py_func, (i64, ty(cn.Scan(col, col)))),
        "pairs, count": (cn.pairs_source(), (i64, numba.boolean, ty(C), ty(cn.Out(col, col)))),
        "pairs, "
        "list": (cn.pairs_source(), (i64, numba.boolean, ty(C), ty(cn.Out(col, col.astype(neighbours.NBR))))),
        "rebuild: wrap": (cr._wrap.py_func, (i64, ty(cr.Wrap(p.x, p.x[0], p.x[0], p.x[0] > 0)))),
        "rebuild: "
        "owners": (cr._owners.py_func, (i64, numba.float64, ty(cr.Owners(p.x, p.x[0], col, sim.halo.owner,
                                                                                 col, col)))),
        "rebuild: equal": (cr._equal.py_func, (i64, ty(col), i64, ty(col))),
        "rebuild: inside": (cr._inside.py_func,
                            (i64, ty(cr.Inside(p.x, p.x[0], p.x[0], p.x[0], p.x[0], col)))),
        "rebuild: kinds": (cr._kinds.py_func, (i64, numba.boolean, ty(cr.Kinds(p.kind, col, col, col)))),
        "rebuild: compact": (cr._compact.py_func, (i64, numba.boolean, ty(cr.Compact(col, col, col)))),
        "rebuild: fill": (cr._fill.py_func, (i64, i64, ty(p.x), ty(p.x[0]))),
        "rebuild: arange": (cr._arange.py_func, (i64, i64, ty(col))),
    }


def of(sim):
    """name -> (the kernel's Python function, its argument types) for every kernel a run of
    sim's case launches."""
    return {**_stages(sim), **_updates(sim), **_rows(sim), **_build(sim)}
