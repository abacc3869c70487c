"""The CUDA devices this process sees (numba-cuda, the `cuda` extra), which of them each rank of a
node takes (its local rank modulo their number), and whether the MPI library can send device
buffers itself (CUDA-aware), so that the halo's blocks go from GPU to GPU, or they go through the
host; `mpsph info` prints them."""
import ctypes
import os
import shutil
import subprocess

# MPSPH_GPU_MPI: where the halo's blocks wait for MPI with backend 'cuda' (auto: on the device
# where the MPI library says it takes device buffers)
GPU_MPI = ("auto", "device", "host")


def cuda_devices():
    """([(id, name, (major, minor), total memory in bytes)], why there are none ("" when some)).
    Under numba-cuda's simulator (NUMBA_ENABLE_CUDASIM=1) the one simulated device, its memory
    unbounded."""
    try:
        from numba import cuda
    except ImportError as exc:
        return [], f"numba-cuda is not installed ({exc}); pip install -e '.[cuda]'"
    try:
        if not cuda.is_available():
            return [], "no CUDA driver or device is visible to numba-cuda"
        out = []
        for gpu in cuda.gpus:
            with gpu:
                ctx = cuda.current_context()
                name = getattr(ctx.device, "name", b"simulated (NUMBA_ENABLE_CUDASIM)")
                out.append((gpu.id, name.decode() if isinstance(name, bytes) else str(name),
                            tuple(ctx.device.compute_capability), ctx.get_memory_info().total))
        return out, ""
    except Exception as exc:            # a driver that is there but fails to start
        return [], "the CUDA driver failed: " + (str(exc).strip().splitlines() or ["?"])[0]


def device_of(local_rank, n_devices):
    """The device a rank takes: its rank among the ranks of its node, modulo the devices there."""
    return local_rank % n_devices


def cuda_aware_mpi():
    """Whether the MPI library takes device buffers: MPIX_Query_cuda_support(), the run-time
    answer of Open MPI's and MPICH's extension (a library built with CUDA can have it switched
    off); else whether Open MPI was built with CUDA support (ompi_info's
    opal_built_with_cuda_support, or mpi_built_with_cuda_support in older releases); None when
    neither can be read."""
    try:
        from mpi4py import MPI  # noqa: F401  (the library loaded, and initialised)
        query = getattr(ctypes.CDLL(None), "MPIX_Query_cuda_support", None)
    except ImportError:
        query = None
    if query is not None:
        return bool(query())
    exe = shutil.which("ompi_info")
    if exe is None:
        return None
    try:
        r = subprocess.run([exe, "--parsable", "--all"], capture_output=True, text=True, timeout=60,
                           stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None
    for line in r.stdout.splitlines():
        if "built_with_cuda_support:value:" in line:
            return line.rsplit(":", 1)[1].strip() == "true"
    return None


def gpu_mpi():
    """("device" or "host", why): where the CUDA backend's halo blocks are when MPI sends and
    receives them; MPSPH_GPU_MPI (GPU_MPI) overrides what the library says of itself."""
    asked = os.environ.get("MPSPH_GPU_MPI", "auto").strip().lower() or "auto"
    if asked not in GPU_MPI:
        raise ValueError(f"MPSPH_GPU_MPI = {asked!r}: allowed are {', '.join(GPU_MPI)}")
    if asked != "auto":
        return asked, f"MPSPH_GPU_MPI={asked}"
    aware = cuda_aware_mpi()
    return ("device" if aware else "host"), {True: "the MPI library is CUDA-aware",
                                             False: "the MPI library is not CUDA-aware",
                                             None: "whether the MPI library is CUDA-aware is "
                                                   "unknown"}[aware] \
        + "; MPSPH_GPU_MPI=device|host overrides"


def describe(ranks):
    """The lines `mpsph info` prints about the GPUs, for a job of `ranks` ranks on one node."""
    found, why = cuda_devices()
    if not found:
        lines = [f"CUDA devices: none ({why})"]
    else:
        lines = [f"CUDA devices: {len(found)}"]
        lines += [f"  GPU {i}: {name}, compute capability {cc[0]}.{cc[1]}, "
                  + (f"{total / 2**30:.1f} GiB" if total != float("inf") else "memory unbounded")
                  for i, name, cc, total in found]
        shown = max(ranks, len(found))
        lines.append("  each rank takes GPU (its local rank mod the node's GPUs): "
                     + ", ".join(f"rank {r} -> GPU "
                                 f"{found[device_of(r, len(found))][0]}" for r in range(min(shown, 8)))
                     + (", ..." if shown > 8 else ""))
    aware = cuda_aware_mpi()
    lines.append(
        "CUDA-aware MPI: "
        + {True: "yes", False: "no", None: "unknown (no MPIX_Query_cuda_support, no ompi_info)"}[aware]
    )
    try:
        where, why = gpu_mpi()
        lines.append("  the halo's blocks for other ranks: " + (
            "sent and received in device buffers (" if where == "device" else "staged through the host (")
            + why + "), a step's field updates and a rebuild's alike")
    except ValueError as exc:
        lines.append(f"  {exc}")
    lines.append("backend 'cuda' (--backend cuda) runs the stages, the integrator, the dt limits, the checks "
                 "and the halo's copies and the neighbour rebuild (its decisions, its moves, the lists) on "
                 "the GPU")
    return lines
