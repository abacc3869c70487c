"""The interface's force totals (mpsph.drops.surface_forces) at the start of a drop case, on
any rank count: `python surface_force_driver.py CASE {circle|flat} OUT.json [--set K=V ...]`.

`flat` makes the fluid on the side x > 1 of the box phase 1, so that the interface is the plane
x = 1, with the case's linear temperature along it (droplet2d/3d: T = y); its totals are taken
over the particles with 0.5 < y < 1.5, one unit of interface length (2D) away from the walls.
`circle` keeps the case's drop (a circle or sphere in the same uniform gradient)."""
import argparse
import json

import numpy as np

from mpsph.case import load
from mpsph.particles import FLUID
from mpsph.solver import Simulation
from mpsph import drops

FLAT_AT = 1.0            # the plane x = FLAT_AT
WINDOW = (0.5, 1.5)      # the stretch of y the flat totals cover


def build(case_file, shape, sets=()):
    """A Simulation of `case_file` with its derived fields current, and the rows of its owned fluid
    that the totals cover (None: all)."""
    case = load(case_file, list(sets))
    sim = Simulation(case)
    select = None
    if shape == "flat":
        p, n = sim.p, sim.p.n_own
        fluid = p.kind[:n] == FLUID
        phase = np.where(fluid & (p.x[:n, 0] > FLAT_AT), 1, 0).astype(p.phase.dtype)
        rho0 = np.asarray(case.rho0_ph)[phase]
        p.phase[:n] = phase
        p.m[:n] = np.where(fluid, rho0 * case.dx**case.dim, p.m[:n])
        p.rho[:n] = np.where(fluid, rho0, p.rho[:n])
        sim.rebuild()                  # the ghosts take the new phases
        y = p.x[sim.fluid, 1]
        select = (y > WINDOW[0]) & (y < WINDOW[1])
        if case.dim == 3:              # and a unit square of the plane: 0.5 < z < 1.5 as well
            z = p.x[sim.fluid, 2]
            select &= (z > WINDOW[0]) & (z < WINDOW[1])
    sim.refresh()
    return case, sim, select


def totals(case_file, shape, sets=()):
    case, sim, select = build(case_file, shape, sets)
    s = drops.surface_forces(sim, select)
    return case, {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in s.items()}


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("shape", choices=("circle", "flat"))
    ap.add_argument("out")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    case, s = totals(a.case, a.shape, a.set)
    from mpi4py import MPI
    if MPI.COMM_WORLD.Get_rank() == 0:
        with open(a.out, "w") as f:
            json.dump(s, f)
