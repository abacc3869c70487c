"""Recursive coordinate bisection (RCB) of the global cell grid, weighted by work per cell.

A pure function of the global weights, so every rank computes the same boxes.  Works for any
rank count: a group of P ranks is split into P//2 and P - P//2 ranks along its longest axis,
at the cut that gives each side its share of the weight.
"""
import numpy as np


def rcb(weights, nranks):
    """Boxes [lo, hi) in cell indices (array (nranks, 2, 3)) covering the grid `weights` (3D array)."""
    dims = np.array(weights.shape, dtype=np.int64)
    boxes = np.zeros((nranks, 2, 3), dtype=np.int64)
    _split(weights, np.zeros(3, dtype=np.int64), dims.copy(), 0, nranks, boxes)
    return boxes


def _split(w, lo, hi, first, count, boxes):
    if count == 1:
        boxes[first, 0] = lo
        boxes[first, 1] = hi
        return
    ext = hi - lo
    axis = int(np.argmax(ext))              # longest axis (ties: x before y before z)
    if ext[axis] < 2:
        raise ValueError(f"cannot split {ext.tolist()} cells among {count} ranks: too many ranks for this "
                         "grid")
    sub = w[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
    prof = sub.sum(axis=tuple(a for a in range(3) if a != axis)).astype(np.float64)
    left = count // 2
    total = prof.sum()
    cum = np.cumsum(prof)
    if total > 0:
        target = total * left / count
        cut = int(np.searchsorted(cum, target)) + 1      # first slab index of the right part
        # the cut closest to the target, keeping at least one slab each side
        if cut > 1 and abs(cum[cut - 2] - target) <= abs(cum[cut - 1] - target):
            cut -= 1
    else:
        cut = int(round(ext[axis] * left / count))
    cut = min(max(cut, 1), ext[axis] - 1)
    mid = lo.copy()
    mid[axis] += cut
    hi_left = hi.copy()
    hi_left[axis] = mid[axis]
    _split(w, lo, hi_left, first, left, boxes)
    _split(w, mid, hi, first + left, count - left, boxes)


def owner_map(boxes, dims):
    """Dense map cell -> owning rank."""
    m = np.full(tuple(int(d) for d in dims), -1, dtype=np.int32)
    for r, (lo, hi) in enumerate(boxes):
        m[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] = r
    return m


def imbalance(work):
    """max / mean - 1 of the per-rank work."""
    work = np.asarray(work, dtype=np.float64)
    mean = work.mean()
    return float(work.max() / mean - 1.0) if mean > 0 else 0.0
