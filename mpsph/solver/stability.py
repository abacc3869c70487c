"""Stability checks after every step: a run that goes unstable stops on every rank with a
diagnosis naming the step, the time, the particle and the limit it broke, not a page of NaNs."""
import math

import numpy as np

from mpsph.sph.updates import UNSTABLE


class Unstable(RuntimeError):
    """The run broke a stability limit; the message names step, time, particle and limit, and
    `diagnosis` holds them for summary.json: step, t, gid, x, limit (LIMITS) and what broke it."""

    def __init__(self, message, **diagnosis):
        super().__init__(message)
        self.diagnosis = diagnosis


# the limits a run can break, as summary.json's "unstable.limit" names them ("pair_distance":
# mpsph.solver.health, at each check)
LIMITS = ("finite", "sound_speed", "wall", "pair_distance")


def flag(sim):
    """The reduction (Simulation.largest's) that flags the particles the check stops on
    (mpsph.sph.updates.UNSTABLE, the conditions of _local), where they are held."""
    c = sim.case
    return UNSTABLE, c.c**2, 0.5 * c.dx, "fluid"


def check(sim, flagged):
    """Stop with a diagnosis, on every rank, when a field is not finite, a particle outruns
    the sound speed or leaves the box on any rank (the lowest rank's finding is reported).
    `flagged`: the largest value of the flag on this rank; the diagnosis, on the host, follows
    only when a particle is flagged."""
    try:
        if not flagged == 0:
            sim.sync()
            _local(sim)
        found = None
    except Unstable as exc:
        found = str(exc), exc.diagnosis
    if sim.nranks > 1:
        found = next((f for f in sim.comm.allgather(found) if f is not None), None)
    if found is not None:
        raise Unstable(found[0], **found[1])


def _local(sim):
    p, c, f = sim.p, sim.case, sim.fsel
    if sim.fluid.size == 0:
        return
    where = f"step {sim.step_count}, t = {sim.t:.6g}"

    def at(i, limit, **what):
        return dict(step=sim.step_count, t=sim.t, gid=int(p.gid[i]), x=p.x[i].tolist(), limit=limit, **what)

    for name in ("x", "v", "rho", "T"):
        a = getattr(p, name)[f]
        bad = ~np.isfinite(a) if a.ndim == 1 else ~np.isfinite(a).all(axis=1)
        if bad.any():
            i = sim.fluid[np.flatnonzero(bad)[0]]
            raise Unstable(f"{where}: {name} is not finite at particle gid {p.gid[i]}, "
                           f"x = {p.x[i].tolist()} (limit: finite fields)", **at(i, "finite", field=name))
    if c.do_flow:
        speed2 = np.einsum("ij,ij->i", p.v[f], p.v[f])
        k = int(np.argmax(speed2))
        if speed2[k] > c.c**2:
            i = sim.fluid[k]
            raise Unstable(f"{where}: |v| = {math.sqrt(speed2[k]):.4g} exceeds the sound speed "
                           f"c = {c.c:.4g} at particle gid {p.gid[i]}, x = {p.x[i].tolist()}",
                           **at(i, "sound_speed", speed=math.sqrt(speed2[k]), bound=c.c))
        # a particle whose centre passes the first dummy layer (half a spacing behind the wall
        # surface) has left: closer than that the wall pressure still pushes it back
        tol = 0.5 * c.dx
        for a in range(sim.dim):
            if c.periodic[a]:
                continue
            xa = p.x[f, a]
            out = (xa < sim.lo[a] - tol) | (xa > sim.hi[a] + tol)
            if out.any():
                i = sim.fluid[np.flatnonzero(out)[0]]
                raise Unstable(f"{where}: particle gid {p.gid[i]} left the domain through axis {'xyz'[a]} at "
                               f"x = {p.x[i].tolist()} (limit: within dx/2 of the wall surface)",
                               **at(i, "wall", axis="xyz"[a], bound=tol))
