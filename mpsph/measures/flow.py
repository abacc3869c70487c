"""Measures of any flow, summed exactly across ranks: the mean density, the kinetic energy and
the largest speed of the fluid."""
import math

import numpy as np

from mpsph.decomposition import comm as mpi


def mean_density(sim):
    """The fluid's mean density in units of each phase's rho0, summed exactly: a density that
    drifts in a closed box (the continuity equation's, over long runs) shows here."""
    p, f = sim.p, sim.fluid
    rel = p.rho[f] / np.asarray(sim.case.rho0_ph)[p.phase[f]]
    total, n = mpi.exact_sum(sim.comm, np.column_stack([rel, np.ones_like(rel)]))
    return float(total / n)


def kinetic_energy(sim):
    """Summed exactly (the steady-state stop may act on it)."""
    p, f = sim.p, sim.fluid
    return 0.5 * mpi.exact_sum(sim.comm, p.m[f] * np.einsum("ij,ij->i", p.v[f], p.v[f]))


def max_speed(sim):
    p, f = sim.p, sim.fluid
    return math.sqrt(mpi.allmax(sim.comm, float(np.max(np.einsum("ij,ij->i", p.v[f], p.v[f]), initial=0.0))))
