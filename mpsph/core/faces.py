"""Which face of the box a point outside it lies behind: the lattice gives a wall particle the
condition of that face, and the wall-heat measure sums a wall's heat by it."""
import numpy as np


def symmetry_faces(case):
    """(dim, 2) booleans: which faces (axis; low, high) are symmetry faces."""
    return np.array([[case.face(f"{'xyz'[a]}_{s}").type == "symmetry" for s in ("lo", "hi")]
                     for a in range(case.dim)], dtype=bool)


def behind(size, x, mirror=None):
    """How far points lie behind the low and the high faces per axis of a box of `size`, and the
    face each belongs to: the axis of deepest penetration (ties, as the floats fall, to the lower
    axis) and side.  With `mirror` (symmetry_faces) a point behind a wall as well as a symmetry
    face belongs to the wall, as the reflection of a wall point is a wall point: its depths behind
    the symmetry faces are zero."""
    below = np.maximum(0.0, -x)
    above = np.maximum(0.0, x - np.asarray(size))
    if mirror is not None and mirror.any():
        at_wall = (((below > 0.0) & ~mirror[:, 0]) | ((above > 0.0) & ~mirror[:, 1])).any(axis=1)[:, None]
        below = np.where(at_wall & mirror[:, 0], 0.0, below)
        above = np.where(at_wall & mirror[:, 1], 0.0, above)
    axis = np.argmax(np.maximum(below, above), axis=1)
    return below, above, axis, above[np.arange(len(x)), axis] > 0.0


def face_index(size, periodic, x, mirror=None):
    """The face each point of x lies behind (behind()), as 2 axis + 1 on the high side: x_lo 0,
    x_hi 1, y_lo 2, ...  A periodic image of a wall (a ghost) lies outside the box along the
    periodic axes: those are wrapped first."""
    x = np.array(x, dtype=np.float64)
    for a, wrap in enumerate(periodic):
        if wrap:
            x[:, a] = np.mod(x[:, a], size[a])
    _, _, axis, side_hi = behind(size, x, mirror)
    return 2 * axis + side_hi
