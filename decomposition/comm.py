"""The MPI communicator and the few collectives the solver needs (exact ones for the dynamics:
min and max; sums only for diagnostics)."""
import math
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


def allmin(comm, value):
    """Minimum over ranks of a number or, elementwise, of an array (exact)."""
    from mpi4py import MPI
    return _allreduce(comm, value, MPI.MIN)


def allsum(comm, value):
    """Sum over ranks (for counts and reports: with floats the order of the partial sums depends
    on the rank count; what steers a run uses exact_sum)."""
    from mpi4py import MPI
    return _allreduce(comm, value, MPI.SUM)


# every finite double is an integer multiple of 2^-1074; mantissas are split in halves of 27 bits
# so that the int64 sums of up to 2^36 of them cannot overflow
_UNIT = 1074
_HALF = 27


def _exact_columns(a):
    """The exact sums of the columns of `a` (n, k), as Python ints in units of 2^-1074: the
    mantissas' halves are summed in int64 per binary exponent (one pass), the bins in Python."""
    mant, expo = np.frexp(a)                         # a = mant 2^expo, 0.5 <= |mant| < 1
    m = (mant * 2.0**53).astype(np.int64)            # exact: 53 bits
    # a = m 2^(shift - 1074); shift >= -52 (subnormals), so shift + 53 indexes a bin
    bin_of = expo.astype(np.int64) - 53 + _UNIT + 53
    hi, lo = m >> _HALF, m & ((1 << _HALF) - 1)
    out = []
    for col in range(a.shape[1]):
        his = np.zeros(2 * (_UNIT + 53), dtype=np.int64)
        los = np.zeros_like(his)
        np.add.at(his, bin_of[:, col], hi[:, col])
        np.add.at(los, bin_of[:, col], lo[:, col])
        total = 0
        for b in np.flatnonzero(his | los):
            part, shift = (int(his[b]) << _HALF) + int(los[b]), int(b) - 53
            # below 2^-1022 the shift is negative and the part divisible by 2^-shift
            total += part << shift if shift >= 0 else part >> -shift
        out.append(total)
    return out


def exact_sum(comm, values):
    """The sum over all ranks of `values` (n,) or of each column of (n, k), rounded once from the
    exact sum: the same bits however the rows are split among ranks, so a decision taken on it
    (the steady-state stop) does not depend on the rank count.  Non-finite input gives nan."""
    a = np.asarray(values, dtype=np.float64)
    cols = a.reshape(a.shape[0], math.prod(a.shape[1:]))     # -1 fails on a rank with no rows
    finite = bool(np.all(np.isfinite(cols)))
    local = _exact_columns(cols) if finite else None
    parts = comm.allgather(local) if comm.Get_size() > 1 else [local]
    if any(p is None for p in parts):
        out = np.full(cols.shape[1], np.nan)
    else:   # Python ints add exactly, in any order; int / int is correctly rounded
        out = np.array([sum(col) / (1 << _UNIT) for col in zip(*parts)])
    return float(out[0]) if a.ndim == 1 else out.reshape(a.shape[1:])


def allgather_rows(comm, gid, *arrays):
    """Rows of every rank, concatenated and sorted by global id, identical on every rank."""
    if comm.Get_size() > 1:
        parts = comm.allgather((gid,) + arrays)
        gid = np.concatenate([p[0] for p in parts])
        arrays = tuple(np.concatenate([p[k + 1] for p in parts]) for k in range(len(arrays)))
    order = np.argsort(gid, kind="stable")
    return (gid[order],) + tuple(a[order] for a in arrays)


def _node(comm):
    from mpi4py import MPI
    return comm.Split_type(MPI.COMM_TYPE_SHARED)


def local_ranks(comm):
    """Ranks of this job on this node."""
    return _node(comm).Get_size() if comm.Get_size() > 1 else 1


def local_rank(comm):
    """This rank's rank among the ranks of its node."""
    return _node(comm).Get_rank() if comm.Get_size() > 1 else 0


def sharing(comm, device):
    """The ranks of this node that take the same `device` as this one (a communicator; None on
    one rank): what they hold together must fit it."""
    return _node(comm).Split(device, comm.Get_rank()) if comm.Get_size() > 1 else None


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
