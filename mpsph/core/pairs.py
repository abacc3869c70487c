"""Pairs of points within a radius from k-d trees, in a fixed order: the wall-Nusselt fit and a
continuation's fit of one run's state onto another's lattice take their neighbours from here."""
import numpy as np


def pairs(targets, points, size, periodic, radius):
    """(target, point) index pairs (k, j) closer than radius in a box of `size`, periodic along
    the `periodic` axes, in a fixed order (by target, then point), whatever the tree's (coincident
    points are pairs too), with their separations points[j] - targets[k] (the nearest image
    along the periodic axes)."""
    # imported here, not with the module: a third of a second of every run's start
    from scipy.spatial import cKDTree
    size = np.asarray(size, dtype=np.float64)
    per = np.asarray(periodic, dtype=bool)
    # periodic axes wrap; the others get a box too large to wrap within a radius
    box = np.where(per, size, 4.0 * size)
    m = cKDTree(np.mod(targets, box), boxsize=box).sparse_distance_matrix(
        cKDTree(np.mod(points, box), boxsize=box), radius, output_type="coo_matrix"
    )
    order = np.lexsort((m.col, m.row))
    k, j = m.row[order].astype(np.int64), m.col[order].astype(np.int64)
    s = points[j] - targets[k]
    s[:, per] -= size[per] * np.round(s[:, per] / size[per])
    return k, j, s
