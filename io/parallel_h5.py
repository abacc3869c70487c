"""Parallel HDF5 through h5py's mpio driver: files shared by all ranks, each rank writing or
reading its own rows of every dataset.

Every rank calls each write, even one with no rows: in collective mode a rank that skips a call
(h5py returns early on an empty selection, and a scalar broadcast such as `dset[a:b] = 0.0`
issues a different number of writes) leaves the others waiting forever.  So writes go through
the low-level interface with an explicit empty selection.
"""
import h5py
import numpy as np


def open_file(path, mode, comm):
    """An HDF5 file opened by every rank of `comm` (plain POSIX on one rank)."""
    if comm.Get_size() == 1:
        return h5py.File(path, mode)
    return h5py.File(path, mode, driver="mpio", comm=comm)


def row_layout(comm, n):
    """(first row of this rank, total rows): ranks' blocks in rank order, offsets by exscan."""
    if comm.Get_size() == 1:
        return 0, n
    off = comm.exscan(n)
    return (off or 0), comm.allreduce(n)


def _transfer(dset, collective):
    dxpl = h5py.h5p.create(h5py.h5p.DATASET_XFER)
    if dset.file.driver == "mpio":
        dxpl.set_dxpl_mpio(h5py.h5fd.MPIO_COLLECTIVE if collective else h5py.h5fd.MPIO_INDEPENDENT)
    return dxpl


def write_rows(dset, first, rows, collective=True):
    """Write `rows` (a whole array of any dtype, converted to the dataset's) at row `first`.
    Every rank calls this for every dataset; a dataset with no rows at all is skipped by all
    alike (its shape is global)."""
    if dset.shape[0] == 0:
        return
    tail = dset.shape[1:]
    rows = np.ascontiguousarray(rows, dtype=dset.dtype).reshape((-1,) + tail)
    n = rows.shape[0]
    fspace = dset.id.get_space()
    mspace = h5py.h5s.create_simple((max(n, 1),) + tail)
    if n:
        fspace.select_hyperslab((first,) + (0,) * len(tail), (n,) + tail)
    else:
        fspace.select_none()
        mspace.select_none()
        rows = np.zeros((1,) + tail, dtype=dset.dtype)
    dset.id.write(mspace, fspace, rows, dxpl=_transfer(dset, collective))


def read_rows(dset, first, stop):
    """Rows [first, stop) of a dataset, read independently (a rank that meets a damaged file
    must not leave the others inside a collective call)."""
    return dset[first:stop]


def share(n_total, rank, nranks):
    """Rows [a, b) of an n_total-row dataset that `rank` reads: equal contiguous shares."""
    return n_total * rank // nranks, n_total * (rank + 1) // nranks
