"""Point-to-point exchange of row blocks with a set of partner ranks (non-blocking sends and
receives; counts first, then data).  A block sent to oneself is copied, not messaged, so the
same code serves the periodic images of a single rank.  The blocks may be device arrays (the
CUDA backend's with a CUDA-aware MPI: mpi4py takes their __cuda_array_interface__), with
receive buffers made by `empty`."""
import numpy as np

TAG_COUNT = 11
TAG_DATA = 12


def exchange(comm, partners, send, ncols, dtype=np.float64, tag=TAG_DATA, counts=None, empty=np.empty):
    """Send send[r] (rows x ncols) to every partner r and return {r: rows received from r}.

    `partners` must be symmetric (r lists me iff I list r).  `counts` {r: rows expected}, when
    known from the plan, saves the count messages.  `empty(shape, dtype)` makes the receive
    buffers; a block that is not a numpy array is sent as it is (contiguous, of `dtype`, and
    complete: a device buffer's kernels synchronised)."""
    me = comm.Get_rank() if comm is not None else 0
    none = np.zeros((0, ncols), dtype=dtype)
    out = {}
    if counts is None:
        counts = {}
        reqs = []
        bufs = {}
        for r in partners:
            if r == me:
                counts[r] = len(send.get(r, none))
                continue
            bufs[r] = np.zeros(1, dtype=np.int64)
            reqs.append(comm.Irecv(bufs[r], source=r, tag=TAG_COUNT))
        mine = {}
        for r in partners:
            if r != me:
                mine[r] = np.array([len(send.get(r, none))], dtype=np.int64)
                reqs.append(comm.Isend(mine[r], dest=r, tag=TAG_COUNT))
        if reqs:
            from mpi4py import MPI
            MPI.Request.Waitall(reqs)
        for r, b in bufs.items():
            counts[r] = int(b[0])
    reqs = []
    for r in partners:
        if r == me:
            out[r] = np.array(send.get(r, none), dtype=dtype, copy=True).reshape(-1, ncols)
            continue
        out[r] = empty((counts[r], ncols), dtype)
        if counts[r]:
            reqs.append(comm.Irecv(out[r], source=r, tag=tag))
    keep = []
    for r in partners:
        if r != me:
            blk = send.get(r, none)
            if isinstance(blk, np.ndarray):
                blk = np.ascontiguousarray(blk, dtype=dtype)
            if blk.size:
                keep.append(blk)
                reqs.append(comm.Isend(blk, dest=r, tag=tag))
    if reqs:
        from mpi4py import MPI
        MPI.Request.Waitall(reqs)
    return out
