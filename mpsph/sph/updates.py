"""The per-particle updates of a step outside the stages: the integrator's arithmetic
on the state, and the per-particle values of the step's reductions (the dt limits' speeds, the
skin test's displacement, the stability check), as one item, `update_item(k, op, items, U, C)`,
that the CPU loop `update` runs in parallel spans and a GPU kernel (mpsph.gpu.stages) runs in
one thread per item, so that on the CUDA backend the state never leaves the device between
rebuilds.  `op` names the update; U bundles the arrays (`Arrays`), C the step's factors
(`Factors`).  A reduction's per-item value lands in U.out[k], whose maximum the backend takes
(exact in any order).  Each update does the arithmetic of mpsph.solver.integrator's formulas in
their order, one rounding at a time, as numpy's whole-array expressions would.
"""
import math
from collections import namedtuple

import numpy as np
from numba import prange

from mpsph.core.static import njit
from mpsph.sph.loops import SPAN, spans

# the state and rates of mpsph.core.particles, the integrator's copies of the state at the start of
# a step (indexed by item), the reductions' values (by item) and the box the check holds the
# particles in (-inf, inf on periodic axes)
Arrays = namedtuple("Arrays", "x xr v rho T dv drho dT dshift drho_shift x0 v0 rho0 T0 out lo hi")
# a: the step (dt or dt/2; the check: c^2), b: the transport shift's factor (the check: the
# distance past the box a particle may go), and what the case advances
Factors = namedtuple("Factors", "a b flow energy transport")

# the integrator's updates, then the reductions' values from SPEED2 on (update_item dispatches so)
SAVE = 0        # x0, v0, rho0, T0 <- the state
PREDICT = 1     # the midpoint predictor from the saved state, a = dt/2
CORRECT = 2     # the midpoint corrector from the saved state, a = dt, b = dt^2 p_b / 2 (the shift's factor)
KICK = 3        # v, T += a (dv, dT)
DENSITY = 4     # rho += a drho (+ b drho_shift with the transport velocity, b the drift's)
DRIFT = 5       # x += a v (+ b dshift with the transport velocity)
SPEED2 = 6      # out = |v|^2
ACCEL2 = 7      # out = |dv|^2
DISP2 = 8       # out = |x - xr|^2
UNSTABLE = 9    # out = 1 where a field is not finite, |v|^2 > a or x is more than b outside the box
WRITES = {SAVE: ("x0", "v0", "rho0", "T0"), PREDICT: ("x", "v", "rho", "T"), CORRECT: ("x", "v", "rho", "T"),
          KICK: ("v", "T"), DENSITY: ("rho",), DRIFT: ("x",)}   # the reductions write out only


@njit(inline="always", cache=True)
def norm2(a, i):
    s = 0.0
    for c in range(a.shape[1]):
        s += a[i, c] * a[i, c]
    return s


@njit(inline="always", cache=True)
def update_item(k, op, items, U, C):
    """Update `op` at particle items[k]: a step of the integrator's, or a reduction's value."""
    if op < SPEED2:
        advance_item(k, op, items, U, C)
    else:
        value_item(k, op, items, U, C)


@njit(inline="always", cache=True)
def advance_item(k, op, items, U, C):
    """The integrator's update `op` (SAVE to DRIFT) of the state of particle items[k]."""
    i = items[k]
    x, v, rho, T = U.x, U.v, U.rho, U.T
    x0, v0, rho0, T0 = U.x0, U.v0, U.rho0, U.T0
    d = x.shape[1]
    if op == SAVE:
        for c in range(d):
            x0[k, c] = x[i, c]
            v0[k, c] = v[i, c]
        rho0[k] = rho[i]
        T0[k] = T[i]
    elif op == PREDICT:
        if C.flow:
            for c in range(d):
                x[i, c] = x0[k, c] + C.a * v0[k, c]
                v[i, c] = v0[k, c] + C.a * U.dv[i, c]
            rho[i] = rho0[k] + C.a * U.drho[i]
        if C.energy:
            T[i] = T0[k] + C.a * U.dT[i]
    elif op == CORRECT:
        if C.flow:
            half = 0.5 * C.a
            for c in range(d):
                v1 = v0[k, c] + C.a * U.dv[i, c]
                x[i, c] = x0[k, c] + half * (v0[k, c] + v1)
                if C.transport:
                    x[i, c] += C.b * U.dshift[i, c]
                v[i, c] = v1
            rho[i] = rho0[k] + C.a * U.drho[i]
            if C.transport:
                rho[i] += C.b * U.drho_shift[i]
        if C.energy:
            T[i] = T0[k] + C.a * U.dT[i]
    elif op == KICK:
        if C.flow:
            for c in range(d):
                v[i, c] += C.a * U.dv[i, c]
        if C.energy:
            T[i] += C.a * U.dT[i]
    elif op == DENSITY:
        rho[i] += C.a * U.drho[i]
        if C.transport:
            rho[i] += C.b * U.drho_shift[i]
    elif op == DRIFT:
        for c in range(d):
            x[i, c] += C.a * v[i, c]
            if C.transport:
                x[i, c] += C.b * U.dshift[i, c]


@njit(inline="always", cache=True)
def value_item(k, op, items, U, C):
    """Reduction `op`'s value (SPEED2 to UNSTABLE) at particle items[k], into U.out[k]."""
    i = items[k]
    x, v, rho, T, out = U.x, U.v, U.rho, U.T, U.out
    d = x.shape[1]
    if op == SPEED2:
        out[k] = norm2(v, i)
    elif op == ACCEL2:
        out[k] = norm2(U.dv, i)
    elif op == DISP2:
        s = 0.0
        for c in range(d):
            e = x[i, c] - U.xr[i, c]
            s += e * e
        out[k] = s
    elif op == UNSTABLE:
        sx = sv = 0.0
        for c in range(d):
            sx += x[i, c]
            sv += v[i, c]
        bad = not (math.isfinite(sx) and math.isfinite(sv) and math.isfinite(rho[i]) and math.isfinite(T[i]))
        if C.flow and not bad:
            bad = norm2(v, i) > C.a
            for c in range(d):
                bad = bad or x[i, c] < U.lo[c] - C.b or x[i, c] > U.hi[c] + C.b
        out[k] = 1.0 if bad else 0.0


@njit(cache=True, _nrt=False)
def update_span(c, op, items, U, C):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        update_item(k, op, items, U, C)


@njit(parallel=True, cache=True)
def update(op, items, U, C):
    """Update `op` at every particle of `items` (the CPU loop of update_item)."""
    for c in prange(spans(items)):
        update_span(np.int64(c), op, items, U, C)
