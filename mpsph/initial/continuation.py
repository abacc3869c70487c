"""A fresh run's fluid started from another run's checkpoint (initial.from_checkpoint): its
velocity, temperature and pressure fitted onto this case's lattice, so that a finer resolution,
or a nearby Ra, starts from a developed flow instead of from rest (continuation; the cube at
resolution 40 from 30 in docs/validation/cube.md).

Each particle's value is a weighted linear least-squares fit through the checkpoint's fluid
within RADIUS of its spacing: exact for linear fields up to the walls, where a kernel (Shepard)
mean is biased by the missing half of its support.  A fit reads only the checkpoint's fluid, in
global-id order, so the start is the same on any rank count."""
import os
from dataclasses import dataclass

import numpy as np

from mpsph.core.pairs import pairs
from mpsph.core.particles import FLUID
from mpsph.decomposition import comm as mpi
from mpsph.io import checkpoint

RADIUS = 2.5     # in the checkpoint's dx: enough fluid for a 3D linear fit at a box corner
CHUNK = 20000    # particles fitted at once (bounds the pairs held)


@dataclass
class Source:
    """The fluid of a checkpoint, sorted by global id, the same on every rank."""
    path: str
    step: int
    t: float
    dx: float
    x: np.ndarray
    values: np.ndarray       # columns: velocity (dim), T, p

    def onto(self, case, x):
        """The fitted (v, T, p) at positions x of case's fluid."""
        d = case.dim
        out = fit(x, self.x, self.values, case.size, case.periodic, RADIUS * self.dx)
        return out[:, :d], out[:, d], out[:, d + 1]


def probe(case):
    """The header of case's initial.from_checkpoint, read without its particles by one process
    (`mpsph check`); CheckpointError as read() raises it."""
    return _fits(case, checkpoint.peek(_existing(case)))


def read(case, comm):
    """The Source of case's initial.from_checkpoint; CheckpointError (one line, on every rank)
    when the file is not a checkpoint of the same flow, dimension and box."""
    rows, head = checkpoint.read(_existing(case), comm)
    _fits(case, head)
    f = rows.kind == FLUID
    _, x, v, T, p = mpi.allgather_rows(comm, rows.gid[f], rows.x[f], rows.v[f], rows.T[f], rows.p[f])
    return Source(
        path=head["path"],
        step=int(head["step"]),
        t=float(head["t"]),
        dx=1.0 / float(head["case_json"]["geometry"]["resolution"]),
        x=x,
        values=np.column_stack([v, T, p]),
    )


def _existing(case):
    path = case.model.initial.from_checkpoint
    if not os.path.isfile(path):
        raise checkpoint.CheckpointError(f"initial.from_checkpoint: {path}: no such file")
    return path


def _fits(case, head):
    """head, when its checkpoint was written for case's flow, dimension and box."""
    then = head["case_json"]
    for what, old, new in (("dimension", then["case"]["dim"], case.dim),
                           ("box "
                            "(geometry.size)", [float(s) for s in then["geometry"]["size"]], list(case.size)),
                           ("flow", then["physics"]["flow"], case.model.physics.flow)):
        if old != new:
            raise checkpoint.CheckpointError(f"initial.from_checkpoint: {head['path']}: written for {what} "
                                             f"{old}, this case has {new}; a continuation keeps the flow, "
                                             "dimension and box")
    return head


def fit(targets, points, values, size, periodic, radius):
    """Each column of `values` (at `points`) fitted at `targets`: phi(y) = c0 + c . (y - x) by
    weighted least squares over the points within `radius` (weight (1 - r^2/radius^2)^2),
    periodic along the periodic axes of a box of `size`; c0 is the value.  In the same box as
    the points' (read() sees to it) every target has dozens of them within the radius."""
    d = targets.shape[1]
    out = np.empty((len(targets), values.shape[1]))
    for lo in range(0, len(targets), CHUNK):
        t = targets[lo:lo + CHUNK]
        k, j, s = pairs(t, points, size[:d], periodic[:d], radius)
        s /= radius
        w = (1.0 - np.einsum("ij,ij->i", s, s)) ** 2
        A = np.column_stack([np.ones(len(k)), s])
        n = len(t)
        M = np.empty((n, d + 1, d + 1))
        for a in range(d + 1):
            for b in range(a, d + 1):
                M[:, a, b] = M[:, b, a] = np.bincount(k, weights=w * A[:, a] * A[:, b], minlength=n)
        rhs = np.stack([np.stack([np.bincount(k, weights=w * A[:, a] * values[j, q], minlength=n)
                                  for q in range(values.shape[1])], axis=1) for a in range(d + 1)], axis=1)
        out[lo:lo + CHUNK] = np.linalg.solve(M, rhs)[:, 0, :]
    return out
