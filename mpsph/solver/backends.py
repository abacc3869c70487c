"""Where the stages and the step's updates run (numerics.backend): on the CPU, each stage's numba
loop (mpsph.sph.loops) and the loop of mpsph.sph.updates; with "cuda", their CUDA kernels on
this rank's GPU (mpsph.gpu.backend)."""
import numpy as np

from mpsph.core import neighbours
from mpsph.decomposition.rows import HostRows
from mpsph.sph import updates

BACKENDS = ("cpu", "cuda")


class CPU:
    """The host's arrays are the only ones: nothing to copy."""
    name = "cpu"
    wait = None     # nothing runs asynchronously (a timer's wait: mpsph.solver.timers)

    def run(self, st, items, P, L, M, O):
        st.run(items, P, L, M, O)

    def update(self, op, rows, items, U, C):
        """Update `op` (mpsph.sph.updates) at the particles `items` (the solver's `rows`: "fluid" or
        "owned")."""
        updates.update(op, items, U, C)

    def largest(self, reductions):
        """For each (op, rows, items, U, C) of `reductions`, the largest value of reduction `op`
        over `items` (0 when there are none)."""
        out = []
        for op, _, items, U, C in reductions:
            updates.update(op, items, U, C)
            out.append(float(np.max(U.out[: items.shape[0]], initial=0.0)))
        return out

    def rebuilding(self, p):
        """A rebuild of particles p follows."""

    def fetch(self, p, names):
        """The host's arrays of particles p's named fields current (a rebalance's measure)."""

    # the solver's zeros and index rows: host arrays, the only ones
    zeros = staticmethod(np.zeros)
    arange = staticmethod(np.arange)

    def neighbours(self, p, grid, radius):
        """The neighbour lists of particles p (mpsph.core.neighbours.build)."""
        return neighbours.build(p.x, p.gid, p.kind, p.n_own, grid, radius)

    def rebuilt(self, *bundles):
        """The solver replaced its arrays (a rebuild): `bundles` are all of them."""

    def halo_rows(self, p):
        """What copies and moves particles p's rows (mpsph.decomposition.rows.Rows): their host arrays."""
        return HostRows(p)

    def to_host(self, everything=False):
        """The host's arrays current: what the device wrote since it last did, copied back (on a
        device: all but the stages' within-support lists, mpsph.gpu.copies.DEVICE_ONLY, unless
        `everything`)."""


def make(name, comm, fma=False):
    """The backend `name` (BACKENDS) for this rank; `fma`: the GPU's kernels fuse multiply-adds
    (numerics.gpu_fma)."""
    if name == "cuda":
        from mpsph.gpu.backend import CUDA
        return CUDA(comm, fma)
    return CPU()
