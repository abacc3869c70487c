"""The MPI communicator and the few collectives the solver needs (exact ones for the dynamics:
min and max; sums only for diagnostics)."""
import os

import numpy as np


def world():
    from mpi4py import MPI
    return MPI.COMM_WORLD


def _allreduce(comm, value, op):
    if comm.Get_size() == 1:
        return value
    if isinstance(value, np.ndarray):
        out = np.empty_like(value)
        comm.Allreduce(np.ascontiguousarray(value), out, op=op)
        return out
    return comm.allreduce(value, op=op)


def allmax(comm, value):
    """Maximum over ranks of a number or, elementwise, of an array (exact)."""
    from mpi4py import MPI
    return _allreduce(comm, value, MPI.MAX)


def allsum(comm, value):
    """Sum over ranks (for diagnostics: the order of the partial sums depends on the rank count)."""
    from mpi4py import MPI
    return _allreduce(comm, value, MPI.SUM)


def allgather_rows(comm, gid, *arrays):
    """Rows of every rank, concatenated and sorted by global id, identical on every rank."""
    if comm.Get_size() > 1:
        parts = comm.allgather((gid,) + arrays)
        gid = np.concatenate([p[0] for p in parts])
        arrays = tuple(np.concatenate([p[k + 1] for p in parts]) for k in range(len(arrays)))
    order = np.argsort(gid, kind="stable")
    return (gid[order],) + tuple(a[order] for a in arrays)


def local_ranks(comm):
    """Ranks of this job on this node."""
    from mpi4py import MPI
    return comm.Split_type(MPI.COMM_TYPE_SHARED).Get_size() if comm.Get_size() > 1 else 1


def default_threads(comm):
    """numba threads per rank so that the ranks of a node share its cores without oversubscribing:
    NUMBA_NUM_THREADS when set, else cores // ranks on this node (at least 1)."""
    if os.environ.get("NUMBA_NUM_THREADS"):
        return int(os.environ["NUMBA_NUM_THREADS"])
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, cores // local_ranks(comm))


def run_collectively(fn, *args):
    """Run fn(*args) on every rank; an exception escaping on any one rank prints its message once,
    with the rank, and aborts the whole job (no rank waits forever in a collective).  Errors that
    every rank meets alike are for fn to report and turn into an exit code."""
    import sys
    import traceback
    try:
        return fn(*args)
    except SystemExit:
        raise
    except BaseException as exc:  # noqa: BLE001 - anything, so that no rank is left hanging
        comm = world()
        where = f" (rank {comm.Get_rank()} of {comm.Get_size()})" if comm.Get_size() > 1 else ""
        print(f"mpsph: error{where}: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        if os.environ.get("MPSPH_TRACEBACK"):
            traceback.print_exc()
        if comm.Get_size() > 1:
            comm.Abort(1)
        return 1
