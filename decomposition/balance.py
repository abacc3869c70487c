"""Load balance: the work of the particles per cell of the partition grid, the imbalance across
ranks, and when to repartition.  Every `parallel.rebalance_every` steps (at the next neighbour
rebuild) the imbalance max/mean work - 1 is measured; above `parallel.imbalance` the domain is
cut anew by recursive bisection of the current work (decomposition.partition.rcb).  Work counts
are exact (multiples of 1/4), so every rank takes the same decision."""
import numpy as np

from mpsph.core.particles import FLUID

from .partition import imbalance, rcb

# work of a wall particle relative to a fluid particle (the wall stage against the three fluid
# stages, measured on cavity2d); a multiple of 1/4 keeps the sums exact
WALL_WEIGHT = 0.25


class Balance:
    """The balance schedule of a run and what it measured; a checkpoint keeps `rebalances`,
    `next_check` and `last_imbalance`."""

    def __init__(self, comm, pgrid, every, tolerance):
        self.comm, self.pgrid = comm, pgrid
        self.every, self.tolerance = every, tolerance
        self.rebalances = 0
        self.next_check = every
        self.last_imbalance = None

    def weights(self, p, total=False):
        """Work per cell of the partition grid of the owned particles of `p`; summed over ranks
        when `total` (every rank then holds the same array)."""
        n = p.n_own
        w = self.pgrid.histogram(p.x[:n], np.where(p.kind[:n] == FLUID, 1.0, WALL_WEIGHT))
        if total and self.comm.Get_size() > 1:
            from mpi4py import MPI
            self.comm.Allreduce(MPI.IN_PLACE, w, op=MPI.SUM)
        return w

    def boxes(self, p):
        """A new partition: recursive bisection of the current work of every rank."""
        return rcb(self.weights(p, total=True), self.comm.Get_size())

    def measure(self, p):
        """max/mean - 1 of the work of the ranks, kept as last_imbalance."""
        f = int(np.count_nonzero(p.kind[: p.n_own] == FLUID))
        mine = f + WALL_WEIGHT * (p.n_own - f)
        self.last_imbalance = imbalance(self.comm.allgather(mine) if self.comm.Get_size() > 1 else [mine])
        return self.last_imbalance

    def due(self, step):
        """Whether a balance check is due at a rebuild at this step (the next is then scheduled)."""
        if self.every > 0 and step >= self.next_check:
            self.next_check = step + self.every
            return True
        return False
