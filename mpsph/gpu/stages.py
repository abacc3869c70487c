"""The stages on a GPU: a stage's CUDA kernel runs, in one thread per item,
the same `<stage>_item` that its CPU loop (mpsph.sph.loops) runs in a `prange`, so no term of the model has
a second copy.  numba-cuda compiles the item and the bodies it calls from their Python source
for the device; under its simulator (NUMBA_ENABLE_CUDASIM=1) the kernel's threads run the
item's Python source, which calls the CPU-compiled bodies: that is how the tests check the
launches without a GPU.

The arguments travel as one bundle (`Launch`) of the stage's items and the bundles of
mpsph.sph.model: the simulator passes a tuple's arrays through as they are (a bare array argument
it would wrap in a simulated device array, which a CPU-compiled item cannot take), and the GPU
takes a tuple of device arrays as it does a bare one.  The per-particle updates of a step
(mpsph.sph.updates: the integrator, the values the step's reductions take the largest of) run the
same way, from `updates.update_item`, and the halo's copies of rows (copy_rows).  The solver's
CUDA backend (mpsph.solver.backends) launches them; the neighbour build's kernels are in
mpsph.gpu.neighbours.
"""
import functools
import math
from collections import namedtuple

import numba
import numpy as np
from numba import cuda

from mpsph.sph import updates

THREADS_PER_BLOCK = 128

# NVVM contracts a multiply and an add into one fused multiply-add unless told not to, which rounds
# once where the CPU's build rounds twice; numba-cuda passes no option for it, so every compilation
# of numba-cuda in this process goes through this hook, which adds NVVM's "-fma" with `CONTRACT`
# (numerics.gpu_fma)
CONTRACT = False


def contraction(on):
    """Whether this process's kernels fuse multiply-adds (numerics.gpu_fma): set before the first
    kernel compiles, since a compiled kernel keeps what it was compiled with."""
    global CONTRACT
    if on != CONTRACT and _compiled:
        raise RuntimeError("numerics.gpu_fma cannot change in a process whose kernels are compiled")
    CONTRACT = bool(on)


_compiled = set()      # the settings kernels of this process were compiled with


def _install_hook():
    if numba.config.ENABLE_CUDASIM:
        return
    from numba.cuda.cudadrv import nvvm
    compile_ir = getattr(nvvm.compile_ir, "__wrapped__", nvvm.compile_ir)

    @functools.wraps(compile_ir)
    def without_contraction(llvmir, **options):
        options["fma"] = CONTRACT
        _compiled.add(CONTRACT)
        return compile_ir(llvmir, **options)
    nvvm.compile_ir = without_contraction


_install_hook()

Launch = namedtuple("Launch", "items P L M O")
Update = namedtuple("Update", "items U C")


# under the simulator: 2 blocks of 4 threads
SIM_GRID = (2, 4)

# what this process asked of its device: kernel launches, device allocations, host-to-device copies,
# blocking reads back and waits for the device (every launch takes its grid from launch_grid, every
# array, copy and wait goes through the helpers below), for tests/test_overhead.py and the device check
COUNTS = dict.fromkeys(("launches", "allocations", "uploads", "reads", "waits"), 0)


def launch_grid(n):
    """The launch configuration of a kernel over n > 0 items, each kernel a loop striding over them
    by the grid's size: on a GPU blocks of THREADS_PER_BLOCK threads that cover the items, one
    each; under the simulator, which runs each thread as a Python thread, SIM_GRID's few threads
    take many items each (a copy of 576 rows: 4 ms a launch against 0.4 s with a thread each).
    The items are independent, so the results are the same either way."""
    COUNTS["launches"] += 1
    if numba.config.ENABLE_CUDASIM:
        return SIM_GRID
    return (n + THREADS_PER_BLOCK - 1) // THREADS_PER_BLOCK, THREADS_PER_BLOCK


@functools.cache
def device_function(jitted):
    """A CPU-jitted function (an item, a body) compiled from its Python source as a device function
    inlined into the kernels that call it (a call not inlined would need a CUDA driver to
    compile, so no PTX without a GPU); one per function, whichever kernels take it."""
    return cuda.jit(device=True, inline="always")(jitted.py_func)


def kernel_source(item):
    """The Python kernel that runs `item` for items 0..n-1 of a Launch bundle (one thread each on a
    GPU, launch_grid), the item inlined (device_function)."""
    body = device_function(item)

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
        kernel(loop.item)[launch_grid(n)](
            n, Launch(items, P, L, M, O))


def update_source():
    """The Python kernel that runs update `op` of mpsph.sph.updates for items 0..n-1 of an Update
    bundle, one thread each (inlined as kernel_source's items are)."""
    body = device_function(updates.update_item)

    def run(n, op, B):
        for k in range(cuda.grid(1), n, cuda.gridsize(1)):
            body(k, op, B.items, B.U, B.C)
    return run


@functools.cache
def update_kernel():
    return cuda.jit(update_source())


def update(op, items, U, C):
    """Update `op` (mpsph.sph.updates) at every particle of `items` on the device."""
    n = items.shape[0]
    if n:
        update_kernel()[launch_grid(n)](n, op, Update(items, U, C))


def reduce_source():
    """The Python kernel that takes the largest value of reduction `op` of mpsph.sph.updates over items
    0..n-1 of an Update bundle into slots[slot]: each thread the largest of its items (written to
    U.out by update_item, as on the CPU), each block the largest of its threads', then one atomic
    max a block.  The values are never negative, and a maximum is exact in any order; a NaN,
    which a maximum would pass over, marks slots[SLOTS + slot] instead."""
    body = device_function(updates.update_item)

    def run(n, op, slot, B, slots):
        part = cuda.shared.array(THREADS_PER_BLOCK, numba.float64)
        t = cuda.threadIdx.x
        m = 0.0
        nan = False
        for k in range(cuda.grid(1), n, cuda.gridsize(1)):
            body(k, op, B.items, B.U, B.C)
            v = B.U.out[k]
            if v > m:
                m = v
            elif v != v:
                nan = True
        part[t] = m
        cuda.syncthreads()
        s = cuda.blockDim.x // 2
        while s > 0:
            if t < s and part[t + s] > part[t]:
                part[t] = part[t + s]
            cuda.syncthreads()
            s //= 2
        if t == 0:
            cuda.atomic.max(slots, slot, part[0])
        if nan:
            slots[SLOTS + slot] = 1.0
    return run


@functools.cache
def reduce_kernel():
    return cuda.jit(reduce_source())


# the reductions a step reads back together at most (the stability flag, the skin test's
# displacement and, with kick-drift-kick, the next dt's speed and acceleration: Simulation.step)
SLOTS = 4


class Largest:
    """The largest values of a few reductions, taken on the device into slots that stay there for
    the run, and read back together: one blocking read for all of them."""

    def __init__(self):
        self.slots = device_zeros((2 * SLOTS,))
        self.host = np.zeros(2 * SLOTS) if numba.config.ENABLE_CUDASIM else cuda.pinned_array(2 * SLOTS)
        self.taken = 0

    def take(self, op, items, U, C):
        """Reduction `op` (mpsph.sph.updates) over `items` into the next slot."""
        n = items.shape[0]
        if n:
            reduce_kernel()[launch_grid(n)](n, op, self.taken, Update(items, U, C), self.slots)
        self.taken += 1

    def read(self):
        """The slots taken since the last read, in order (NaN where a value was), and the slots
        zeroed for the next."""
        download(self.slots, self.host)
        out = [math.nan if self.host[SLOTS + j] else float(self.host[j]) for j in range(self.taken)]
        _zero[launch_grid(2 * SLOTS)](2 * SLOTS, self.slots)
        self.taken = 0
        return out


Rows = namedtuple("Rows", "dst src idx shift sign")


@cuda.jit
def _rows(n, A, d0, dc, sc, w, gather, shifted, signed):
    for j in range(cuda.grid(1), n, cuda.gridsize(1)):
        r = A.idx[j] if gather else j
        for c in range(w):
            v = A.src[r, sc + c]
            if signed:
                v = A.sign[j, c] * v
            if shifted:
                v += A.shift[j, c]
            A.dst[d0 + j, dc + c] = v


def copy_rows(n, dst, d0, dc, src, sc, w, idx=None, shift=None, sign=None):
    """The halo's copies on the device: for j < n, columns dc.. of row d0 + j of `dst` take the
    w columns sc.. of row idx[j] (or j) of `src`, times sign[j] (a vector field's reflection) plus
    shift[j] (the positions of an image: mpsph.core.particles.mapped); the arrays are 2D (a field
    of one column as n x 1), and travel as one bundle (an image's src is its dst, which the
    simulator would copy twice if passed bare)."""
    if n:
        A = Rows(dst, src, idx if idx is not None else _no_rows(), shift if shift is not None else dst,
                 sign if sign is not None else dst)
        _rows[launch_grid(n)](
            n, A, d0, dc, sc, w, idx is not None, shift is not None, sign is not None)


Images = namedtuple("Images", "fields idx shift sign vectors")


@cuda.jit
def _images(n, start, shifted, signed, B):
    for j in range(cuda.grid(1), n, cuda.gridsize(1)):
        r = B.idx[j]
        for f in range(len(B.fields)):
            a = B.fields[f]
            for c in range(a.shape[1]):
                v = a[r, c]
                if signed and B.vectors[f]:
                    v = B.sign[j, c] * v
                if f == shifted:
                    v += B.shift[j, c]
                a[start + j, c] = v


def copy_images(n, start, fields, idx, shift, shifted, sign=None, vectors=()):
    """This rank's own images on the device, every field in one launch: for j < n, row start + j
    of each array of `fields` (rows x columns, of one type) takes its row idx[j], times sign[j]
    where `vectors` marks the array a vector field (with `sign`: a reflection), the array at index
    `shifted` (the positions; -1: none) plus shift[j] (mpsph.core.particles.mapped)."""
    if n:
        _images[launch_grid(n)](n, start, shifted, sign is not None,
                                Images(tuple(fields), idx, shift, shift if sign is None else sign,
                                       tuple(vectors) if sign is not None else (False,) * len(fields)))


@functools.cache
def _no_rows():
    """The row list copy_rows takes when it gathers none (an int64 array, so one kernel types)."""
    return to_device(np.zeros(1, dtype=np.int64))


def device_empty(shape, dtype=np.float64):
    COUNTS["allocations"] += 1
    return np.empty(shape, dtype) if numba.config.ENABLE_CUDASIM else cuda.device_array(shape, dtype)


@cuda.jit
def _zero(n, a):
    for i in range(cuda.grid(1), n, cuda.gridsize(1)):
        a[i] = 0


def device_zeros(shape, dtype=np.float64):
    """A device array of zeros, made on the device (no host array copied)."""
    COUNTS["allocations"] += 1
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
    COUNTS["allocations"] += 1
    COUNTS["uploads"] += 1
    return np.array(a) if numba.config.ENABLE_CUDASIM else cuda.to_device(a)


def upload(a, dev):
    """Host array `a` copied into the device array `dev` of its shape."""
    COUNTS["uploads"] += 1
    if numba.config.ENABLE_CUDASIM:
        np.copyto(dev, a)
    else:
        dev.copy_to_device(a)


def synchronize():
    """Wait for the kernels launched so far (before MPI reads a device buffer they wrote)."""
    COUNTS["waits"] += 1
    if not numba.config.ENABLE_CUDASIM:
        cuda.synchronize()


def download(dev, a):
    """A device copy back into its host array `a`."""
    COUNTS["reads"] += 1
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
