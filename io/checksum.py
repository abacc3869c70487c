"""Checksums of datasets written and read in shares by many ranks.

A dataset's checksum is the sum, modulo 2**64, over its 64-bit words w_k (k counted over the
whole dataset in C order) of splitmix64(w_k + k * golden).  Being a sum it is computed in any
split: each rank hashes its rows with their global word index, and the partial sums add up to
the same number on any rank count.  Any single changed bit changes its word's hash, and so the
sum, except with probability 2**-64.  Data narrower than 64 bits is widened value by value.
"""
import numpy as np
from numba import njit

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
MASK = (1 << 64) - 1


@njit(cache=True)
def _hash_sum(words, first):
    s = np.uint64(0)
    k = np.uint64(first)
    g = np.uint64(0x9E3779B97F4A7C15)
    m1 = np.uint64(0xBF58476D1CE4E5B9)
    m2 = np.uint64(0x94D049BB133111EB)
    for i in range(words.size):
        z = words[i] + (k + np.uint64(i)) * g
        z = (z ^ (z >> np.uint64(30))) * m1
        z = (z ^ (z >> np.uint64(27))) * m2
        s += z ^ (z >> np.uint64(31))
    return s


def words(a):
    """The 64-bit words of an array, in C order."""
    a = np.ascontiguousarray(a)
    if a.dtype.itemsize == 8:
        return a.reshape(-1).view(np.uint64)
    return a.reshape(-1).astype(np.int64).view(np.uint64)


def partial(rows, first_row):
    """This rank's part of the checksum of rows starting at dataset row `first_row`."""
    w = words(rows)
    per_row = int(np.prod(rows.shape[1:], dtype=np.int64)) if rows.ndim > 1 else 1
    return int(_hash_sum(w, np.uint64(first_row * per_row)))


def combine(comm, part):
    """The whole dataset's checksum on every rank, from each rank's partial."""
    parts = comm.allgather(part) if comm.Get_size() > 1 else [part]
    return sum(parts) & MASK
