"""The stages on a GPU (issue 16, first step): a stage's CUDA kernel runs, in one thread per item,
the same `scheme.<stage>_item` that its CPU loop runs in a `prange`, so no term of the model has
a second copy.  numba-cuda compiles the item and the bodies it calls from their Python source
for the device; under its simulator (NUMBA_ENABLE_CUDASIM=1) the kernel's threads run the
item's Python source, which calls the CPU-compiled bodies: that is how the tests check the
launches without a GPU.

The arguments travel as one bundle (`Launch`) of the stage's items and the bundles of
mpsph.scheme: the simulator passes a tuple's arrays through as they are (a bare array argument
it would wrap in a simulated device array, which a CPU-compiled item cannot take), and the GPU
takes a tuple of device arrays as it does a bare one.  The per-particle updates of a step
(mpsph.updates: the integrator, the values the step's reductions take the largest of) run the
same way, from `updates.update_item`, and the halo's copies of rows (copy_rows).  The solver's
CUDA backend (mpsph.backends) launches them; the neighbour build's kernels are in
mpsph.cuda_neighbours.
"""
import functools
from collections import namedtuple

import numba
import numpy as np
from numba import cuda

from . import scheme, updates

THREADS_PER_BLOCK = 128

Launch = namedtuple("Launch", "items P L M O")
Update = namedtuple("Update", "items U C")


# under the simulator: 2 blocks of 4 threads
SIM_GRID = (2, 4)


def launch_grid(n):
    """The launch configuration of a kernel over n > 0 items, each kernel a loop striding over them
    by the grid's size: on a GPU blocks of THREADS_PER_BLOCK threads that cover the items, one
    each; under the simulator, which runs each thread as a Python thread, SIM_GRID's few threads
    take many items each (a copy of 576 rows: 4 ms a launch against 0.4 s with a thread each).
    The items are independent, so the results are the same either way."""
    if numba.config.ENABLE_CUDASIM:
        return SIM_GRID
    return (n + THREADS_PER_BLOCK - 1) // THREADS_PER_BLOCK, THREADS_PER_BLOCK


def item_of(loop):
    """The item (scheme.<stage>_item) of a stage's CPU loop (scheme.<stage>)."""
    return getattr(scheme, loop.__name__ + "_item")


def kernel_source(item):
    """The Python kernel that runs `item` for items 0..n-1 of a Launch bundle (one thread each on a
    GPU, launch_grid).  The item is compiled from its source as a device function inlined into the kernel (a call
    the kernel did not inline would need a CUDA driver to compile, so no PTX without a GPU)."""
    body = cuda.jit(device=True, inline="always")(item.py_func)

    def run(n, B):
        for k in range(cuda.grid(1), n, cuda.gridsize(1)):
            body(k, B.items, B.P, B.L, B.M, B.O)
    return run


@functools.cache
def kernel(item):
    return cuda.jit(kernel_source(item))


def launch(loop, items, P, L, M, O):
    """Runs the stage whose CPU loop is `loop` over `items` on the device: the bundles hold
    device arrays (host arrays under the simulator, device_bundle)."""
    n = items.shape[0]
    if n:
        kernel(item_of(loop))[launch_grid(n)](
            n, Launch(items, P, L, M, O))


def update_source():
    """The Python kernel that runs update `op` of mpsph.updates for items 0..n-1 of an Update
    bundle, one thread each (inlined as kernel_source's items are)."""
    body = cuda.jit(device=True, inline="always")(updates.update_item.py_func)

    def run(n, op, B):
        for k in range(cuda.grid(1), n, cuda.gridsize(1)):
            body(k, op, B.items, B.U, B.C)
    return run


@functools.cache
def update_kernel():
    return cuda.jit(update_source())


def update(op, items, U, C):
    """Update `op` (mpsph.updates) at every particle of `items` on the device."""
    n = items.shape[0]
    if n:
        update_kernel()[launch_grid(n)](n, op, Update(items, U, C))


@functools.cache
def _max():
    return cuda.reduce(lambda a, b: max(a, b))


def largest(out, n):
    """The largest of device array out[:n], 0 when n is 0 (the values are never negative)."""
    return float(_max()(out[:n], init=0.0)) if n else 0.0


Rows = namedtuple("Rows", "dst src idx shift")


@cuda.jit
def _rows(n, A, d0, dc, sc, w, gather, shifted):
    for j in range(cuda.grid(1), n, cuda.gridsize(1)):
        r = A.idx[j] if gather else j
        for c in range(w):
            v = A.src[r, sc + c]
            if shifted:
                v += A.shift[j, c]
            A.dst[d0 + j, dc + c] = v


def copy_rows(n, dst, d0, dc, src, sc, w, idx=None, shift=None):
    """The halo's copies on the device: for j < n, columns dc.. of row d0 + j of `dst` take the
    w columns sc.. of row idx[j] (or j) of `src`, plus shift[j] (the positions of a periodic
    image); the arrays are 2D (a field of one column as n x 1), and travel as one bundle (a
    periodic image's src is its dst, which the simulator would copy twice if passed bare)."""
    if n:
        A = Rows(dst, src, idx if idx is not None else _no_rows(), shift if shift is not None else dst)
        _rows[launch_grid(n)](
            n, A, d0, dc, sc, w, idx is not None, shift is not None)


@functools.cache
def _no_rows():
    """The row list copy_rows takes when it gathers none (an int64 array, so one kernel types)."""
    return to_device(np.zeros(1, dtype=np.int64))


def device_empty(shape, dtype=np.float64):
    return np.empty(shape, dtype) if numba.config.ENABLE_CUDASIM else cuda.device_array(shape, dtype)


@cuda.jit
def _zero(n, a):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        a[i] = 0


def device_zeros(shape, dtype=np.float64):
    """A device array of zeros, made on the device (no host array copied)."""
    if numba.config.ENABLE_CUDASIM:
        return np.zeros(shape, dtype)
    a = cuda.device_array(shape, dtype)
    flat = a.reshape(a.size)
    if a.size:
        _zero[launch_grid(a.size)](a.size, flat)
    return a


def select(gpu):
    """Make GPU `gpu` this process's device (under the simulator there is one)."""
    if not numba.config.ENABLE_CUDASIM:
        cuda.select_device(gpu)


def to_device(a):
    """A device copy of host array `a` (under the simulator, a host copy: the kernels' threads read
    and write it as a GPU would its own memory)."""
    return np.array(a) if numba.config.ENABLE_CUDASIM else cuda.to_device(a)


def synchronize():
    """Wait for the kernels launched so far (before MPI reads a device buffer they wrote)."""
    if not numba.config.ENABLE_CUDASIM:
        cuda.synchronize()


def download(dev, a):
    """A device copy back into its host array `a`."""
    if numba.config.ENABLE_CUDASIM:
        np.copyto(a, dev)
    else:
        dev.copy_to_host(a)


def device_bundle(bundle):
    """The bundle with its arrays copied to the device."""
    return type(bundle)(*(to_device(a) if isinstance(a, np.ndarray) else a for a in bundle))


def host_arrays(bundle):
    """The bundle's arrays as host arrays (copied from the device; as they are under the simulator)."""
    return type(bundle)(*(a.copy_to_host() if hasattr(a, "copy_to_host") else a for a in bundle))
