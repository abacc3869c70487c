"""What the state says about a run's health at each check, short of a stability limit
(mpsph.solver.stability): the closest pair of particles (in dx; particles that clump or interpenetrate
close it), the largest density deviation from the phase's reference, the density's largest
departure from the particles' own, m/V with V = 1/sum W (`density_drift`: zero by summation; with
the continuity equation it grows when the particles move in a way the equation does not follow,
as the transport velocity's shift moves them), the share of the fluid
at the EOS clamp (rho/rho0 < 0.98, where the pressure stops falling: a fluid pulled apart), and,
in a drop scene, the share of particles with more than three quarters of their fluid neighbours
of the other phase (the phases mixing: at a resolved interface, even the curved one of a drop at
R/dx 10, no particle has more than 57%).  summary.json's "health" keeps the worst of each over
the run, with the step and time it was seen, so a run that went unstable shows what went wrong
first.  One of them is a stability limit of its own, checked at each check: particles closer than
PAIR_LIMIT dx have collapsed onto each other.  Past CFL 1 the Taylor-Green runs lose most of
their kinetic energy that way without a field going bad (their closest pairs 0.003-0.012 dx), but
the quintic kernel at low viscosity pairs particles as close as 0.014 dx while the mode keeps
within 3% (docs/validation/stability.md): the limit is set where the particles coincide, below
every accurate run's, and the closest pair above it is a warning in summary.json, not a stop."""
import math

import numpy as np
from numba import njit, prange

from mpsph.core.particles import FLUID
from mpsph.decomposition import comm as mpi
from mpsph.solver.stability import Unstable
from mpsph.sph.eos import CLAMP
from mpsph.sph.vectors import comp, separation

PAIR_LIMIT = 0.005    # in dx: closer than this two particles have collapsed onto each other

# the worst values summary.json keeps, and in which direction "worse" lies
WORST = {"closest_pair": min, "density_deviation": max, "density_drift": max, "eos_clamp_share": max,
         "mixed_share": max}


@njit(parallel=True, cache=True)
def _pairs(x, phase, kind, items, start, nbr, r2max, closest, mixed):
    """closest[k]: the squared distance to the nearest listed neighbour of particle items[k];
    mixed[k]: 1 where more than three quarters of its fluid neighbours within the support are of
    the other phase."""
    d = x.shape[1]
    for k in prange(items.shape[0]):
        i = items[k]
        xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
        best = math.inf
        other = same = 0
        for s in range(start[i], start[i + 1]):
            j = nbr[s]
            rr = separation(x, xi0, xi1, xi2, j, d)[3]
            best = min(best, rr)
            if rr < r2max and kind[j] == FLUID:
                if phase[j] == phase[i]:
                    same += 1
                else:
                    other += 1
        closest[k] = best
        mixed[k] = 1.0 if other > 3 * same else 0.0


def measure(sim, where=False):
    """This check's values (the same on every rank), from the host's arrays (after sim.refresh);
    with `where`, also "closest_at": (gid, x) of the particle of the closest pair (the lowest gid
    of those at the smallest distance, on whichever rank holds it)."""
    p, c, f = sim.p, sim.case, sim.fluid
    n = f.size
    closest, mixed = np.full(n, math.inf), np.zeros(n)
    if n:
        nl = sim.nl
        _pairs(p.x, p.phase, p.kind, f, nl.start, nl.nbr, sim.r2max, closest, mixed)
    ratio = p.rho[f] / np.asarray(c.rho0_ph)[p.phase[f]] if n else np.zeros(0)
    drift = np.abs(p.rho[f] * p.V[f] / p.m[f] - 1.0) if n else np.zeros(0)
    total = mpi.allsum(sim.comm, n)
    def share(count):
        return (mpi.allsum(sim.comm, int(count)) / total if total else 0.0)
    low = mpi.allmin(sim.comm, float(closest.min(initial=math.inf)))
    out = {"closest_pair": math.sqrt(low) / c.dx,
            "density_deviation": mpi.allmax(sim.comm, float(np.abs(ratio - 1.0).max(initial=0.0))),
            "density_drift": mpi.allmax(sim.comm, float(drift.max(initial=0.0))),
            "eos_clamp_share": share(np.count_nonzero(ratio < CLAMP)),
            "mixed_share": share(np.count_nonzero(mixed)) if c.biphase else 0.0}
    if where:
        at = f[closest == low]
        mine = (int(p.gid[at].min()), p.x[at[p.gid[at].argmin()]].tolist()) if at.size else None
        found = [m for m in (sim.comm.allgather(mine) if sim.nranks > 1 else [mine]) if m is not None]
        out["closest_at"] = min(found) if found else None
    return out


class Health:
    """The worst of each value of measure() over the run, with the step and time it was seen."""

    def __init__(self, prior=None):
        self.worst = dict(prior or {})

    def after_check(self, sim):
        """Record this check's values; stop the run (stability.Unstable, on every rank) when its
        closest pair is under PAIR_LIMIT dx."""
        now = measure(sim, where=True)
        at = now.pop("closest_at")
        for name, value in now.items():
            pick = WORST[name]
            held = self.worst.get(name)
            if not math.isfinite(value):      # no particle with a neighbour on any rank
                continue
            if held is None or pick(value, held["value"]) != held["value"]:
                self.worst[name] = {"value": value, "step": int(sim.step_count), "t": sim.t}
        d = now["closest_pair"]
        if d < PAIR_LIMIT and at is not None:
            gid, x = at
            raise Unstable(f"step {sim.step_count}, t = {sim.t:.6g}: particle gid {gid} at x = {x} is "
                           f"{d:.3g} dx from its nearest neighbour (limit: closest pair >= {PAIR_LIMIT} dx; "
                           "particles collapsing onto each other: a time step too long, or the quintic "
                           "kernel's pairing at low viscosity, docs/validation/stability.md)",
                           step=sim.step_count, t=sim.t, gid=gid, x=x, limit="pair_distance", distance=d,
                           bound=PAIR_LIMIT)

    def state(self):
        return {name: dict(v) for name, v in self.worst.items()}
