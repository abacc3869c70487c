"""The pair interactions of the model (paper eqs 1-5, 11; docs/model.md §2-4) as numba stages.

Stage A  number density: V_i = 1 / sum_j W_ij and the EOS (eq. 4) for fluid.
Stage B  walls (Adami et al. 2012): pressure extrapolated with the body force,
         no-slip velocity and temperature extrapolated linearly through the
         wall surface, from the fluid around each dummy particle.
Stage C  interface (bi-phase scenes): colour gradient grad C (eq. 8) and grad T; then the
         curvature div n (eqs 9-10) from the normals of the neighbours, ghosts included,
         then averaged over the interface.
Stage D  rates: continuity (eq. 1), momentum (eq. 3) with the Hu & Adams volume
         factor V_i^2 + V_j^2 and the background pressure P0, energy (eq. 5),
         body force and Boussinesq buoyancy (eq. 11); in bi-phase scenes the
         inter-particle averages of eq. (2), the CSF force (eq. 6) with the
         Marangoni stress and the interface sharpness term Theta (docs/model.md §4).

Each stage is a particle body, `<stage>_at(i, P, L, M[, O])`: what particle i gathers from its
neighbours, the same function for the CPU and the GPU, compiled to PTX by
tests/test_ptx.py.  Bodies take scalars and arrays only, bundled by name: P the particle arrays
(`Parts`), L the neighbour lists and the kernel (`Pairs`), M the model's constants (`Model`), O
the owned-only outputs (`Owned`); they allocate nothing.  `<stage>_item(k, items, P, L, M, O)`
stores the body's values for particle items[k]: the one piece that the CPU loop of a stage,
`<stage>(items, P, L, M, O)`, runs over `items` (the particles it updates) in parallel spans and
that a GPU kernel runs in one thread per item.  Sums over j run in the neighbour list's
canonical order and never use fastmath, so they are bitwise reproducible on any rank count.
One definition serves 2D and 3D: vectors are carried as three scalars, the third zero in 2D.
The loops compile once per form of the model (dimension, kernel, the case's switches: `Model`),
with those known at compile time, so that a 2D scene does no third-component arithmetic and a
single-phase isothermal one carries no interface or energy branch.  What each stage reads and writes, and
so the halo updates between them, is declared in mpsph.solver.stages.
"""
import math
from collections import namedtuple

import numpy as np
from numba import prange

from mpsph.core.particles import FLUID, MIRROR, T_DIRICHLET
from mpsph.core.static import njit, static, value
from mpsph.sph.kernels import dwdq
from mpsph.sph.kernels import w as kw

# cap on the wall extrapolation ratio d_wall / d_fluid of the wall stage (Morris et al. 1997 use
# 1.5; 3 keeps the linear extrapolation exact for the first three dummy layers: Poiseuille 0.25%
# against 1.1% at dx = 1/30)
WALL_RATIO_CAP = 3.0

# eps^2 = (0.01 h)^2 in units of h^2: keeps the 1/(r^2 + eps^2) of the pair gradients finite
EPS2_OVER_H2 = 1e-4

# a normal enters the curvature (eq. 9) where |grad C| exceeds this, in units of 1/h: farther
# from the interface the colour gradient is the tail of the kernel and its direction noise
CURVATURE_THRESHOLD = 0.03

VISC_HU_ADAMS = 0
VISC_PAPER = 1
VISCOSITY_FORMS = {"hu-adams": VISC_HU_ADAMS, "paper": VISC_PAPER}

CURV_CORRECTED = 0
CURV_PAPER = 1
CURVATURE_FORMS = {"corrected": CURV_CORRECTED, "paper": CURV_PAPER}

SURF_CSF = 0
SURF_STRESS = 1
SURFACE_FORMS = {"csf": SURF_CSF, "stress": SURF_STRESS}

# the particle arrays the stages read and write (mpsph.core.particles.FIELDS), owned rows then ghosts
Parts = namedtuple("Parts", "x v vw wn wd kind tbc Tw T rho p V m phase gc curv")
# the neighbour lists (CSR: the neighbours of i are nbr[start[i]:start[i+1]], within the support
# plus the skin); those of a fluid particle within the support itself, in the same order, as the
# number density last found them (near[start[i]:start[i] + n_near[i]], so that the later passes
# of an evaluation skip the skin pairs without testing them); and the kernel's h, normalisation
# s and the square of its support
Pairs = namedtuple("Pairs", "start nbr near n_near h s r2max")
# the model's constants: per-phase tables (indexed by the phase label) and the tables of the mean
# across phases (mu_x[a, b] between phases a and b; kappa_x[a, b] that mean over kappa of phase a,
# numerics.interface_mean), the colour gradient's weights colour_x[a, b] and the share of the
# Marangoni stress per phase (interface_weights), the body forces, the
# ambient phase's rho0 and P0 (the wall EOS), the background pressure of the momentum equation,
# the surface tension, the stage constants above and whether the density is the summation one (a
# test per particle, not per pair); then its form, what the loops compile for: the dimension, the
# kernel id, the viscosity and curvature forms and the switches (flow, energy, bi-phase), each a
# `static` value
Model = namedtuple("Model", "rho0_ph P0_ph mu_ph kappa_ph cp_ph mu_x kappa_x colour_x marangoni_ph gravity "
                            "buoyancy T_ref rho0 P0 pb sigma0 sigma_T sharpness ratio_cap threshold "
                            "summation dim kernel visc_form curv_form surf_form flow energy biphase")
# outputs of owned particles: the rates of stage D (particle fields, written in owned rows), and
# grad T, the averaged curvature and the viscous force of the jump in mu (owned-only arrays)
Owned = namedtuple("Owned", "drho dv dT dshift gT curv vjump")


# the fields of Model that are `static` (the form); a stage's loop compiles for those it reads
STATICS = ("dim", "kernel", "visc_form", "curv_form", "surf_form", "flow", "energy", "biphase")


def restricted(M, form):
    """M with the statics outside `form` set to 0: a stage's loop given it compiles once for all
    the models that agree on the statics it reads (mpsph.solver.stages declares them)."""
    return M._replace(**{k: static(0) for k in STATICS if k not in form})


def interface_means(values, form):
    """The tables of the mean of `values` (one per phase) between phases a and b, harmonic,
    2 q_a q_b / (q_a + q_b) (eq. 2), or arithmetic, (q_a + q_b) / 2, and of that mean over q_a."""
    q = np.asarray(values, dtype=np.float64)
    a, b = q[:, None], q[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):     # a case without q (no energy: kappa 0)
        if form == "harmonic":
            mean, over_a = 2.0 * a * b / (a + b), 2.0 * b / (a + b)
        else:
            mean, over_a = 0.5 * (a + b), (a + b) / (2.0 * a)
    return np.nan_to_num(mean), np.nan_to_num(over_a)


def interface_weights(case):
    """The colour gradient's weights colour_x[a, b] = rho0_a / (rho0_a + rho0_b) (eq. 8, at the
    phases' reference densities: the weights of a pair sum to 1 whatever the compression, and
    are constants of the phases) and marangoni_ph[a], what the Marangoni stress of a particle
    of phase a takes of the colour gradient's weight: its viscosity's share mu_a / (mu_a + mu_b)
    over colour_x[a, b], b the other phase (docs/model.md §4, the split of a tangential force
    across the interface)."""
    rho0, mu = np.asarray(case.rho0_ph, dtype=np.float64), np.asarray(case.mu_ph, dtype=np.float64)
    colour = rho0[:, None] / (rho0[:, None] + rho0[None, :])
    other = np.arange(len(mu))[::-1]          # two phases: the other one; one phase: itself
    with np.errstate(divide="ignore", invalid="ignore"):     # a case without flow: mu 0
        share = np.nan_to_num(mu / (mu + mu[other]), nan=0.5) / colour[np.arange(len(mu)), other]
    return colour, share


def model_of(case):
    """The Model of a case.  The background pressure acts in the momentum equation only without
    the transport velocity (eq. 3); with it, on the particles' transport (mpsph.solver.simulation)."""
    nm = case.model.numerics
    colour_x, marangoni_ph = interface_weights(case)
    return Model(
        rho0_ph=np.asarray(case.rho0_ph),
        P0_ph=np.asarray(case.P0_ph),
        mu_ph=np.asarray(case.mu_ph),
        kappa_ph=np.asarray(case.kappa_ph),
        cp_ph=np.asarray(case.cp_ph),
        mu_x=interface_means(case.mu_ph, nm.interface_mean)[0],
        kappa_x=interface_means(case.kappa_ph, nm.interface_mean)[1],
        colour_x=colour_x,
        marangoni_ph=marangoni_ph,
        gravity=np.asarray(case.gravity, dtype=np.float64),
        buoyancy=np.asarray(case.buoyancy, dtype=np.float64),
        T_ref=float(case.T_ref),
        rho0=float(case.rho0),
        P0=float(case.P0),
        pb=0.0 if nm.transport else case.P0 * case.background,
        sigma0=float(case.sigma0),
        sigma_T=float(case.sigma_T),
        sharpness=float(case.sharpness),
        ratio_cap=WALL_RATIO_CAP,
        threshold=CURVATURE_THRESHOLD / case.h,
        dim=static(case.dim),
        kernel=static(case.kernel_id),
        visc_form=static(VISCOSITY_FORMS[nm.viscosity]),
        curv_form=static(CURVATURE_FORMS[nm.curvature]),
        surf_form=static(SURFACE_FORMS[nm.surface_force]),
        summation=nm.density == "summation",
        flow=static(case.do_flow),
        energy=static(case.do_energy),
        biphase=static(case.biphase),
    )


@njit(inline="always", cache=True)
def comp(a, i, k, d):
    """Component k of row i of an (n, d) array, 0 beyond d: 2D and 3D share one pair loop."""
    return a[i, k] if k < d else 0.0


@njit(inline="always", cache=True)
def square_norm(a, i, d):
    """|a_i|^2 of row i of a in d dimensions, by products (a power would be a library call on the GPU)."""
    c2 = comp(a, i, 2, d)
    return a[i, 0] * a[i, 0] + a[i, 1] * a[i, 1] + c2 * c2


@njit(inline="always", cache=True)
def separation(x, xi0, xi1, xi2, j, d):
    """x_i - x_j as three components (the third 0 in 2D) and its square length."""
    d0 = xi0 - x[j, 0]
    d1 = xi1 - x[j, 1]
    rr = d0 * d0 + d1 * d1
    d2 = 0.0
    if d > 2:
        d2 = xi2 - x[j, 2]
        rr += d2 * d2
    return d0, d1, d2, rr


# the clamp on the density ratio in the EOS: below it the pressure stops falling, so a fluid
# pulled apart does not pull itself into clumps (the tensile instability)
CLAMP = 0.98
CLAMP7 = CLAMP ** 7       # (a power in a kernel would be a library call on the GPU)


@njit(inline="always", cache=True)
def eos(rho, rho0, P0):
    """Eq. (4) with the clamp on the density ratio."""
    r = rho / rho0
    if r < CLAMP:
        r = CLAMP
    r2 = r * r
    return P0 * (r2 * r2 * r2 * r - 1.0)


@njit(inline="always", cache=True)
def root7(r):
    """r^(1/7) for r > 0 by Newton's iteration from the tangent 1 + (r - 1)/7, which lies above
    the root (the root is concave in r), so the iterates fall until rounding stops them: within
    an ulp of the root (r up to 1e12 within the cap on iterations), from +, -, * and / alone,
    each correctly rounded on the CPU and the GPU alike, where a library's pow may round
    differently on each.  The step is taken as a correction, so its own rounding is small."""
    y = 1.0 + (r - 1.0) / 7.0
    for _ in range(200):
        y3 = y * y * y
        step = (y - r / (y3 * y3)) / 7.0
        nxt = y - step
        if not (step > 0.0 and nxt < y):
            break
        y = nxt
    return y


@njit(inline="always", cache=True)
def eos_inverse(p, rho0, P0):
    r = p / P0 + 1.0
    if r < CLAMP7:
        r = CLAMP7
    return rho0 * root7(r)


# -- stage A -------------------------------------------------------------------------------
@njit(inline="always", cache=True)
def number_density_at(i, P, L, M):
    """(V_i, rho_i, p_i) of fluid particle i: V_i = 1/sum_j W_ij over all neighbours (self
    included) and p_i from the EOS; with the summation density (M.summation) the density is
    m_i / V_i instead of the integrated continuity equation (else rho_i as it is); and the number
    of neighbours within the support, which it lists in L.near for the later passes.  The kernel
    is 0 beyond its support and the list takes every pair (advancing only past those within), so
    the skin pairs need no branch."""
    x, nbr = P.x, L.nbr
    near = L.near      # bound to a name: numba 0.68 drops stores through a namedtuple field here
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    acc = kw(kid, 0.0, L.s)
    base = L.start[i]
    c = 0
    for k in range(base, L.start[i + 1]):
        j = nbr[k]
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        acc += kw(kid, math.sqrt(rr) * hinv, L.s)
        near[base + c] = j       # c <= k - base: never past i's own segment
        c += 1 if rr < L.r2max else 0
    rhoi = P.m[i] * acc if M.summation else P.rho[i]
    ph = P.phase[i]
    return 1.0 / acc, rhoi, eos(rhoi, M.rho0_ph[ph], M.P0_ph[ph]), c


# A stage's CPU loop runs its items in spans of SPAN, one serial loop (`<stage>_span`) per
# prange iteration, the item inlined into it, as the GPU kernels inline it too.  Inlined into the
# prange loop itself, numba drops an item's stores through the bundles (p, V, n_near left
# unwritten), as it does a body's (docs/architecture.md); called per particle, the bundles passed
# each time made the run 2.4 times slower.  The spans compile without numba's reference counting
# (`_nrt=False`: they allocate nothing), whose increments and decrements of every array taken
# from a bundle, per item, made the run 1.3 times slower (the prange loops prune them).  The span
# index is cast to int64: numba types a prange index as int64 before the loop becomes parallel
# and as uint64 after, and would compile every span for both.
SPAN = 64


@njit(inline="always", cache=True)
def spans(items):
    """The number of spans of SPAN that cover `items`."""
    return (items.shape[0] + SPAN - 1) // SPAN


@njit(inline="always", cache=True)
def number_density_item(k, items, P, L, M, O):
    """Stage number_density at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    V, rho, p, n_near = P.V, P.rho, P.p, L.n_near
    i = items[k]
    Vi, rhoi, pi, c = number_density_at(i, P, L, M)
    V[i] = Vi
    rho[i] = rhoi
    p[i] = pi
    n_near[i] = c


@njit(cache=True, _nrt=False)
def number_density_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        number_density_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def number_density(items, P, L, M, O):
    for c in prange(spans(items)):
        number_density_span(np.int64(c), items, P, L, M, O)


# -- stage B -------------------------------------------------------------------------------
@njit(inline="always", cache=True)
def walls_at(i, P, L, M):
    """(p, v0, v1, v2, T, rho, V, phase) of dummy wall particle i from the fluid around it (a
    field the case does not evolve comes back as it is).

    Pressure (Adami 2012): p_w = sum_f (p_f + rho_f b_f . (x_w - x_f)) W / sum_f W, with b_f the
    body acceleration of fluid particle f.  Velocity and a Dirichlet temperature are extrapolated
    linearly through the wall surface: phi_w = phi_wall - (d_w / d_f)(phi_f - phi_wall), with
    d_f the kernel-weighted mean distance of the fluid in front of the wall and the ratio
    capped (Morris et al. 1997); an adiabatic wall copies the fluid temperature.  A mirror
    (symmetry face) extrapolates only the normal velocity and copies the tangential one.
    Bi-phase, the dummy takes the phase of most of the fluid around it (kernel-weighted), so that
    an interface meeting the face goes on through it (the colour gradient sees the whole kernel:
    a mirror for a symmetry face, a right contact angle at a wall), and its density from that
    phase's EOS."""
    v, vw, wn, wd, T, p, kind = P.v, P.vw, P.wn, P.wd, P.T, P.p, P.kind
    d = value(M.dim)
    h, T_ref = L.h, M.T_ref
    n0, n1, n2 = wn[i, 0], wn[i, 1], comp(wn, i, 2, d)
    sw, sp, sT, sdist, sv0, sv1, sv2, sc = wall_sums(i, P, L, M)
    pi, v0, v1, v2, Ti = p[i], v[i, 0], v[i, 1], comp(v, i, 2, d), T[i]
    if sw > 0.0:
        ratio = wd[i] / max(sdist / sw, 1e-12 * h)
        if ratio > M.ratio_cap:
            ratio = M.ratio_cap
        if value(M.flow):
            pi = sp / sw
            if kind[i] == MIRROR:
                # the fluid's mean velocity with its normal part reflected, scaled by the ratio
                m0, m1, m2 = sv0 / sw, sv1 / sw, sv2 / sw
                vn = (1.0 + ratio) * (m0 * n0 + m1 * n1 + m2 * n2)
                v0, v1, v2 = m0 - vn * n0, m1 - vn * n1, m2 - vn * n2
            else:
                v0 = vw[i, 0] - ratio * (sv0 / sw - vw[i, 0])
                v1 = vw[i, 1] - ratio * (sv1 / sw - vw[i, 1])
                v2 = comp(vw, i, 2, d) - ratio * (sv2 / sw - comp(vw, i, 2, d))
        if value(M.energy):
            if P.tbc[i] == T_DIRICHLET and kind[i] != MIRROR:
                Ti = P.Tw[i] - ratio * (sT / sw - P.Tw[i])
            else:
                Ti = sT / sw
    else:
        pi, v0, v1, v2 = 0.0, vw[i, 0], vw[i, 1], comp(vw, i, 2, d)
        if value(M.energy):
            Ti = P.Tw[i] if P.tbc[i] == T_DIRICHLET else T_ref
    ph = 1 if value(M.biphase) and sc > 0.5 * sw else 0
    rho0 = M.rho0_ph[ph]
    rhoi = eos_inverse(pi, rho0, M.P0_ph[ph]) if value(M.flow) else rho0
    # the dummy's mass is the ambient phase's: its volume is that of the lattice either way
    return pi, v0, v1, v2, Ti, rhoi, P.m[i] / rhoi * (rho0 / M.rho0), ph


@njit(inline="always", cache=True)
def wall_sums(i, P, L, M):
    """The kernel-weighted sums over the fluid around wall particle i that walls_at extrapolates
    from: (sum W, of the pressure with the body force's hydrostatic part, of T, of the distance
    in front of the wall, of each velocity component, of the drop phase's W)."""
    x, v, wn, wd, T, rho, p, kind = P.x, P.v, P.wn, P.wd, P.T, P.rho, P.p, P.kind
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    gravity, buoyancy, T_ref = M.gravity, M.buoyancy, M.T_ref
    g0, g1, g2 = gravity[0], gravity[1], (gravity[2] if d > 2 else 0.0)
    b0, b1, b2 = buoyancy[0], buoyancy[1], (buoyancy[2] if d > 2 else 0.0)
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    n0, n1, n2 = wn[i, 0], wn[i, 1], comp(wn, i, 2, d)
    sw = 0.0
    sp = 0.0
    sT = 0.0
    sdist = 0.0
    sv0 = 0.0
    sv1 = 0.0
    sv2 = 0.0
    sc = 0.0
    for k in range(L.start[i], L.start[i + 1]):
        j = L.nbr[k]
        if kind[j] != FLUID:
            continue
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        if rr >= L.r2max:
            continue
        wij = kw(kid, math.sqrt(rr) * hinv, L.s)
        sw += wij
        if value(M.biphase) and P.phase[j] != 0:
            sc += wij
        sdist += (-(d0 * n0 + d1 * n1 + d2 * n2) - wd[i]) * wij
        sT += T[j] * wij
        if value(M.flow):
            dT = T[j] - T_ref
            bdot = (g0 + b0 * dT) * d0 + (g1 + b1 * dT) * d1 + (g2 + b2 * dT) * d2
            sp += (p[j] + rho[j] * bdot) * wij
            sv0 += v[j, 0] * wij
            sv1 += v[j, 1] * wij
            sv2 += comp(v, j, 2, d) * wij
    return sw, sp, sT, sdist, sv0, sv1, sv2, sc


@njit(inline="always", cache=True)
def walls_item(k, items, P, L, M, O):
    """Stage walls at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    p, v, T, rho, V, phase = P.p, P.v, P.T, P.rho, P.V, P.phase
    d = value(M.dim)
    i = items[k]
    pi, v0, v1, v2, Ti, rhoi, Vi, ph = walls_at(i, P, L, M)
    if value(M.biphase):
        phase[i] = ph
    p[i] = pi
    T[i] = Ti
    rho[i] = rhoi
    V[i] = Vi
    v[i, 0] = v0
    v[i, 1] = v1
    if d > 2:
        v[i, 2] = v2


@njit(cache=True, _nrt=False)
def walls_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        walls_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def walls(items, P, L, M, O):
    for c in prange(spans(items)):
        walls_span(np.int64(c), items, P, L, M, O)


# -- stage C -------------------------------------------------------------------------------
@njit(inline="always", cache=True)
def interface_at(i, P, L, M):
    """(grad C, grad T) of fluid particle i, three components each (the third 0 in 2D): the colour
    gradient of eq. (8), grad C_i = (1/V_i) sum_{j other phase} (V_i^2 + V_j^2) rho0_i / (rho0_i +
    rho0_j) grad_i W_ij, pointing into the other phase (rho0 the phases' reference densities,
    M.colour_x), and grad T_i = sum_j (T_j - T_i) V_j grad_i W_ij (for the Marangoni stress).  Wall
    particles count with the phase the walls stage gave them."""
    x, V, T, phase = P.x, P.V, P.T, P.phase
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    Vi, Vi2, Ti, phi = V[i], V[i] * V[i], T[i], phase[i]
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        fij = dwdq(kid, math.sqrt(rr) * hinv, L.s) * hinv / math.sqrt(rr)
        if phase[j] != phi:
            f = (Vi2 + V[j] * V[j]) / Vi * M.colour_x[phi, phase[j]] * fij
            c0 += f * d0
            c1 += f * d1
            c2 += f * d2
        if value(M.energy):
            f = (T[j] - Ti) * V[j] * fij
            t0 += f * d0
            t1 += f * d1
            t2 += f * d2
    return c0, c1, c2, t0, t1, t2


@njit(inline="always", cache=True)
def viscous_jump_at(i, P, L, M):
    """(grad v)^T . grad mu at fluid particle i, three components (the third 0 in 2D): the part of
    the viscous force div(mu (grad v + grad v^T)) of an incompressible fluid that the rates' pair
    form, div(mu grad v), leaves out where mu varies, which is across the interface alone.
    Without it the interface carries the tangential stress mu dv_t/dn instead of
    mu (dv_t/dn + dv_n/dt): a drop of viscosity ratio mu_r migrates (4 + 4 mu_r)/(2 + 6 mu_r)
    times too fast in Stokes flow, 1.2 at mu_r = 0.5 (docs/validation/droplet.md).  Both
    gradients are the SPH sums sum_j (q_j - q_i) V_j grad_i W_ij over every neighbour, the walls
    with the velocity and the phase the walls stage gave them."""
    x, v, V, phase = P.x, P.v, P.V, P.phase
    mu_ph = M.mu_ph
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    vi0, vi1, vi2 = v[i, 0], v[i, 1], comp(v, i, 2, d)
    mui = mu_ph[phase[i]]
    # g_ab = d v_b / d x_a and m_b = d mu / d x_b
    g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
    m0 = m1 = m2 = 0.0
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        fV = dwdq(kid, math.sqrt(rr) * hinv, L.s) * hinv / math.sqrt(rr) * V[j]
        u0, u1, u2 = (v[j, 0] - vi0) * fV, (v[j, 1] - vi1) * fV, (comp(v, j, 2, d) - vi2) * fV
        dmu = (mu_ph[phase[j]] - mui) * fV
        m0 += dmu * d0
        m1 += dmu * d1
        m2 += dmu * d2
        g00 += d0 * u0
        g01 += d0 * u1
        g02 += d0 * u2
        g10 += d1 * u0
        g11 += d1 * u1
        g12 += d1 * u2
        g20 += d2 * u0
        g21 += d2 * u1
        g22 += d2 * u2
    return (g00 * m0 + g01 * m1 + g02 * m2, g10 * m0 + g11 * m1 + g12 * m2, g20 * m0 + g21 * m1 + g22 * m2)


@njit(inline="always", cache=True)
def interface_item(k, items, P, L, M, O):
    """Stage interface at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    gc, gT, vjump = P.gc, O.gT, O.vjump
    d = value(M.dim)
    i = items[k]
    c0, c1, c2, t0, t1, t2 = interface_at(i, P, L, M)
    gc[i, 0] = c0
    gc[i, 1] = c1
    gT[i, 0] = t0
    gT[i, 1] = t1
    if d > 2:
        gc[i, 2] = c2
        gT[i, 2] = t2
    # mu varies only where a neighbour has the other phase, where grad C does not vanish; eq.
    # (3)'s central pair form carries the jump's force itself, Hu & Adams' needs it added
    j0 = j1 = j2 = 0.0
    if value(M.flow) and value(M.visc_form) == VISC_HU_ADAMS and (c0 != 0.0 or c1 != 0.0 or c2 != 0.0):
        j0, j1, j2 = viscous_jump_at(i, P, L, M)
    vjump[i, 0] = j0
    vjump[i, 1] = j1
    if d > 2:
        vjump[i, 2] = j2


@njit(cache=True, _nrt=False)
def interface_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        interface_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def interface(items, P, L, M, O):
    for c in prange(spans(items)):
        interface_span(np.int64(c), items, P, L, M, O)


@njit(inline="always", cache=True)
def curvature_at(i, P, L, M):
    """The curvature -div n of fluid particle i, from the normals n_j* = lambda_ij n_j of the neighbours
    whose |grad C| exceeds M.threshold (CURVATURE_THRESHOLD / h) as |grad C_i| must (0
    otherwise), lambda_ij = -1 across phases (eq. 10), with A = sum_j (n_j* - n_i) (x) grad_i W_ij V_j:
      CURV_PAPER, eq. (9): d tr(A) / sum_j |r_ij . grad_i W_ij| V_j, which assumes the neighbours
        fill the kernel isotropically; in the band of interface particles they do not, and the
        curvature of a circle comes out 10% too large at every resolution;
      CURV_CORRECTED: tr(A M^-1), M = sum_j (x_j - x_i) (x) grad_i W_ij V_j, the same sum with the
        kernel gradient corrected on the neighbours present (exact for a linear n field).
    With n pointing out of its own phase the curvature is negative on the convex side, so that
    sigma curv grad C pulls both sides toward the centre of curvature."""
    gc, d = P.gc, value(M.dim)
    t2 = M.threshold * M.threshold
    g2 = square_norm(gc, i, d)
    if g2 <= t2:
        return 0.0
    gi = math.sqrt(g2)
    ni = (gc[i, 0] / gi, gc[i, 1] / gi, (gc[i, 2] / gi if d > 2 else 0.0))
    (a00, a01, a02, a10, a11, a12, a20, a21, a22), (m00, m01, m02, m11, m12, m22), den = \
        curvature_sums(i, P, L, M, ni, t2)
    if den == 0.0:
        return 0.0
    if value(M.curv_form) == CURV_PAPER:
        return -d * (a00 + a11 + a22) / den
    if d == 2:
        return -trace_solve2(a00, a01, a10, a11, m00, m01, m01, m11)
    return -trace_solve3((a00, a01, a02, a10, a11, a12, a20, a21, a22),
                         (m00, m01, m02, m01, m11, m12, m02, m12, m22))


@njit(inline="always", cache=True)
def curvature_sums(i, P, L, M, ni, t2):
    """The sums of curvature_at over the neighbours of fluid particle i, whose own normal is ni
    (a 3-tuple): A row by row, the upper half of the symmetric M, and sum_j |r_ij . grad_i W_ij| V_j."""
    kind, phase, gc, x, V = P.kind, P.phase, P.gc, P.x, P.V
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    ni0, ni1, ni2 = ni
    # A and M as scalars; the third row and column stay 0 in 2D; M is symmetric, so only its
    # upper half is summed
    a00 = a01 = a02 = a10 = a11 = a12 = a20 = a21 = a22 = 0.0
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0
    den = 0.0
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        if kind[j] != FLUID:
            continue
        gj2 = square_norm(gc, j, d)
        if gj2 <= t2:
            continue
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        fV = dwdq(kid, math.sqrt(rr) * hinv, L.s) * hinv / math.sqrt(rr) * V[j]
        lam = 1.0 if phase[j] == phase[i] else -1.0
        gj = math.sqrt(gj2)
        dn0 = lam * gc[j, 0] / gj - ni0
        dn1 = lam * gc[j, 1] / gj - ni1
        a00 += dn0 * d0 * fV
        a01 += dn0 * d1 * fV
        a10 += dn1 * d0 * fV
        a11 += dn1 * d1 * fV
        m00 -= d0 * d0 * fV
        m01 -= d0 * d1 * fV
        m11 -= d1 * d1 * fV
        if d > 2:
            dn2 = lam * gc[j, 2] / gj - ni2
            a02 += dn0 * d2 * fV
            a12 += dn1 * d2 * fV
            a20 += dn2 * d0 * fV
            a21 += dn2 * d1 * fV
            a22 += dn2 * d2 * fV
            m02 -= d0 * d2 * fV
            m12 -= d1 * d2 * fV
            m22 -= d2 * d2 * fV
        den += abs(rr * fV)
    return (a00, a01, a02, a10, a11, a12, a20, a21, a22), (m00, m01, m02, m11, m12, m22), den


@njit(inline="always", cache=True)
def curvature_item(k, items, P, L, M, O):
    """Stage curvature at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    curv = P.curv
    i = items[k]
    curv[i] = curvature_at(i, P, L, M)


@njit(cache=True, _nrt=False)
def curvature_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        curvature_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def curvature(items, P, L, M, O):
    for c in prange(spans(items)):
        curvature_span(np.int64(c), items, P, L, M, O)


@njit(inline="always", cache=True)
def smooth_curvature_at(i, P, L, M):
    """P.curv averaged over the interface particles around fluid particle i, weighted by
    W |grad C| V and with the sign of the other phase reversed.  Each side of the interface sees
    the curvature of its own layer, 1/(R -+ dx/2) on a circle, and a particle is in balance when
    the pressure jump equals sigma times its own curvature: unaveraged, the jump settles at the
    outer side's sigma/(R + dx/2), dx/2R low at every resolution."""
    kind, phase, gc, curv, V, x = P.kind, P.phase, P.gc, P.curv, P.V, P.x
    if curv[i] == 0.0:
        return 0.0
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    gi = math.sqrt(square_norm(gc, i, d))
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    wi = kw(kid, 0.0, L.s) * gi * V[i]
    num = curv[i] * wi
    den = wi
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        if kind[j] != FLUID or curv[j] == 0.0:
            continue
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        wj = kw(kid, math.sqrt(rr) * hinv, L.s) * math.sqrt(square_norm(gc, j, d)) * V[j]
        num += (curv[j] if phase[j] == phase[i] else -curv[j]) * wj
        den += wj
    return num / den


@njit(inline="always", cache=True)
def smooth_curvature_item(k, items, P, L, M, O):
    """Stage smooth_curvature at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    out = O.curv
    i = items[k]
    out[i] = smooth_curvature_at(i, P, L, M)


@njit(cache=True, _nrt=False)
def smooth_curvature_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        smooth_curvature_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def smooth_curvature(items, P, L, M, O):
    for c in prange(spans(items)):
        smooth_curvature_span(np.int64(c), items, P, L, M, O)


@njit(inline="always", cache=True)
def keep_average_item(k, items, P, L, M, O):
    """Between two passes of the curvature average: the averaged curvature of particle items[k]
    becomes the one the next pass averages (a copy: the stage gathers nothing, so has no body)."""
    curv = P.curv
    i = items[k]
    curv[i] = O.curv[i]


@njit(cache=True, _nrt=False)
def keep_average_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        keep_average_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def keep_average(items, P, L, M, O):
    for c in prange(spans(items)):
        keep_average_span(np.int64(c), items, P, L, M, O)


@njit(inline="always", cache=True)
def trace_solve2(a00, a01, a10, a11, m00, m01, m10, m11):
    """tr(A M^-1) of 2 x 2 matrices, by the adjugate."""
    det = m00 * m11 - m01 * m10
    return (a00 * m11 - a01 * m10 - a10 * m01 + a11 * m00) / det


@njit(inline="always", cache=True)
def trace_solve3(a, m):
    """tr(A M^-1) of 3 x 3 matrices given row by row (9-tuples), by the adjugate: (M^-1)_ba =
    c_ba / det, the adjugate's rows being the cofactors transposed."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    c00 = m11 * m22 - m12 * m21
    c01 = m02 * m21 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    c10 = m12 * m20 - m10 * m22
    c11 = m00 * m22 - m02 * m20
    c12 = m02 * m10 - m00 * m12
    c20 = m10 * m21 - m11 * m20
    c21 = m01 * m20 - m00 * m21
    c22 = m00 * m11 - m01 * m10
    det = m00 * c00 + m01 * c10 + m02 * c20
    t = (a00 * c00 + a01 * c10 + a02 * c20 + a10 * c01 + a11 * c11 + a12 * c21
         + a20 * c02 + a21 * c12 + a22 * c22)
    return t / det


# -- the continuity equation (eq. 1), in stage D and as the integrator's own pass ------------
@njit(inline="always", cache=True)
def gradient_factors(kid, rr, hinv, s, eps2):
    """(1/r) dW/dr, so that grad_i W_ij = f (x_i - x_j), and f r^2 / (r^2 + eps^2), from one
    division."""
    r = math.sqrt(rr)
    g = dwdq(kid, r * hinv, s)
    inv = hinv / (r * (rr + eps2))
    return g * (rr + eps2) * inv, g * rr * inv


@njit(inline="always", cache=True)
def continuity_term(P, j, vi, u, r, fij, d):
    """Neighbour j's share of sum_j V_j (v_i - v_j) . grad_i W_ij, with the 3-tuples vi = v_i,
    u = v_i - v_j and r = x_i - x_j; a wall particle enters at its own velocity, not at the
    extrapolated one of the no-slip condition."""
    vi0, vi1, vi2 = vi
    u0, u1, u2 = u
    d0, d1, d2 = r
    if P.kind[j] != FLUID:
        u0 = vi0 - P.vw[j, 0]
        u1 = vi1 - P.vw[j, 1]
        u2 = vi2 - comp(P.vw, j, 2, d)
    return P.V[j] * (u0 * d0 + u1 * d1 + u2 * d2) * fij


@njit(inline="always", cache=True)
def continuity_at(i, P, L, M):
    """d(rho_i)/dt = rho_i sum_j V_j (v_i - v_j) . grad_i W_ij (eq. 1) alone, at the positions,
    velocities and volumes held: the kick-drift-kick integrator takes it at the half-step
    velocity before the drift (mpsph.solver.integrator)."""
    x, v = P.x, P.v
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    eps2 = EPS2_OVER_H2 * L.h * L.h
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    vi0, vi1, vi2 = v[i, 0], v[i, 1], comp(v, i, 2, d)
    acc = 0.0
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        fij, fs = gradient_factors(kid, rr, hinv, L.s, eps2)
        acc += continuity_term(P, j, (vi0, vi1, vi2), (vi0 - v[j, 0], vi1 - v[j, 1], vi2 - comp(v, j, 2, d)),
                               (d0, d1, d2), fij, d)
    return P.rho[i] * acc


@njit(inline="always", cache=True)
def continuity_item(k, items, P, L, M, O):
    """Stage continuity at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    drho = O.drho
    i = items[k]
    drho[i] = continuity_at(i, P, L, M)


@njit(cache=True, _nrt=False)
def continuity_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        continuity_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def continuity(items, P, L, M, O):
    for c in prange(spans(items)):
        continuity_span(np.int64(c), items, P, L, M, O)


# -- stage D -------------------------------------------------------------------------------
@njit(inline="always", cache=True)
def rates_at(i, P, L, M, O):
    """(d(rho)/dt, dv/dt, dT/dt, dshift) of fluid particle i, vectors as three components (the
    third 0 in 2D): eqs (1), (3) and (5) (0 for what the case does not evolve), and
    dshift = -(rho0_i / rho0_ambient)(1/m_i) sum_j (V_i^2 + V_j^2) grad W, the transport
    acceleration per unit background pressure (the same for both phases: the background pressure
    of a phase scales with its density).  M.pb is the background pressure acting in the momentum
    equation.  Properties are per phase; across phases mu and kappa take the harmonic means of
    eq. (2).  Bi-phase (M.biphase): the surface force (surface_force: by default CSF,
    (sigma_i curv_i n_i + s_i (I - n_i n_i) sigma_T grad T_i) |grad C_i| V_i / m_i, s_i the
    phase's share of the Marangoni stress (M.marangoni_ph), sigma_i = sigma0 + sigma_T (T_i - T_ref)), the
    viscous force of the jump in mu, and the sharpness term
    Theta_i = -(sharpness / m_i) sum_{j other phase} (V_i^2 + V_j^2) grad_i W_ij.  The viscous
    forms: momentum_pair."""
    kind, phase = P.kind, P.phase
    x, v, rho, p, T, V = P.x, P.v, P.rho, P.p, P.T, P.V
    do_flow, do_energy, biphase = value(M.flow) > 0, value(M.energy) > 0, value(M.biphase) > 0
    d, kid = value(M.dim), value(M.kernel)
    h = L.h
    eps2 = EPS2_OVER_H2 * h * h
    hinv = 1.0 / h
    vfac = (2.0 + d) if value(M.visc_form) == VISC_PAPER else 1.0
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    vi0, vi1, vi2 = v[i, 0], v[i, 1], comp(v, i, 2, d)
    Vi2 = V[i] * V[i]
    pi, rhoi, Ti, phi = p[i], rho[i], T[i], phase[i]
    visc = vfac * M.mu_ph[phi]
    acc_rho = acc_T = a0 = a1 = a2 = s0 = s1 = s2 = th0 = th1 = th2 = 0.0
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
        fij, fs = gradient_factors(kid, rr, hinv, L.s, eps2)
        vt = Vi2 + V[j] * V[j]
        cross = biphase and phase[j] != phi and kind[j] == FLUID
        vij = visc
        if cross:                              # eq. (2): the means across the interface
            vij = vfac * M.mu_x[phi, phase[j]]
            vf = vt * fij
            th0 += vf * d0
            th1 += vf * d1
            th2 += vf * d2
        if do_flow:
            c_rho, c0, c1, c2, t0, t1, t2 = momentum_pair(P, j, (pi, rhoi, vi0, vi1, vi2),
                                                          (d0, d1, d2, rr, fij, fs, vt), vij, M, eps2)
            acc_rho += c_rho
            a0 += c0
            a1 += c1
            a2 += c2
            s0 += t0
            s1 += t1
            s2 += t2
        if do_energy:
            if cross:
                acc_T += M.kappa_x[phi, phase[j]] * (Ti - T[j]) * vt * fs
            else:
                acc_T += (Ti - T[j]) * vt * fs
    return rates_of(i, P, L, M, O, (acc_rho, acc_T, a0, a1, a2, s0, s1, s2, th0, th1, th2))


@njit(inline="always", cache=True)
def momentum_pair(P, j, own, pair, vij, M, eps2):
    """Neighbour j's shares of fluid particle i's sums in rates_at: the continuity term, the
    pressure and viscous force (three components), the transport sum (three); `own` is i's
    (p, rho, v0, v1, v2), `pair` (r_ij, r^2, the gradient factors, V_i^2 + V_j^2).

    M.visc_form VISC_HU_ADAMS: mu (V_i^2 + V_j^2) (v_i - v_j) (1/r) dW/dr (Hu & Adams 2006, Morris
    1997); VISC_PAPER: eq. (3)'s (2 + d) mu (r_ij . v_ij) / (r^2 + eps^2) (V_i^2 + V_j^2) grad W,
    whose fourth lattice moment is anisotropic at h = 4dx/3 (Poiseuille flow 3.9% off at
    dx = 1/30, against 0.3%)."""
    v, rho, p = P.v, P.rho, P.p
    d = value(M.dim)
    pi, rhoi, vi0, vi1, vi2 = own
    d0, d1, d2, rr, fij, fs, vt = pair
    pb = M.pb
    u0 = vi0 - v[j, 0]
    u1 = vi1 - v[j, 1]
    u2 = vi2 - comp(v, j, 2, d)
    c_rho = continuity_term(P, j, (vi0, vi1, vi2), (u0, u1, u2), (d0, d1, d2), fij, d)
    pt = (pi * rho[j] + p[j] * rhoi) / (rhoi + rho[j])
    vf = vt * fij
    if value(M.visc_form) == VISC_PAPER:
        coef = (-(pt + pb) + vij * (d0 * u0 + d1 * u1 + d2 * u2) / (rr + eps2)) * vf
        cvel = 0.0
    else:
        coef = -(pt + pb) * vf
        cvel = vij * vt * fs
    return (c_rho, coef * d0 + cvel * u0, coef * d1 + cvel * u1, coef * d2 + cvel * u2,
            vf * d0, vf * d1, vf * d2)


@njit(inline="always", cache=True)
def rates_of(i, P, L, M, O, sums):
    """rates_at's result for fluid particle i from its sums over the neighbours (rates_at's order)."""
    acc_rho, acc_T, a0, a1, a2, s0, s1, s2, th0, th1, th2 = sums
    V, T, phase = P.V, P.T, P.phase
    gravity, buoyancy = M.gravity, M.buoyancy
    do_flow, do_energy, biphase = value(M.flow) > 0, value(M.energy) > 0, value(M.biphase) > 0
    d = value(M.dim)
    g2 = gravity[2] if d > 2 else 0.0
    b2 = buoyancy[2] if d > 2 else 0.0
    rhoi, Ti, phi = P.rho[i], T[i], phase[i]
    kappai = M.kappa_ph[phi]
    mi = P.m[i]
    drhoi = f0 = f1 = f2 = dTi = h0 = h1 = h2 = 0.0
    if do_flow:
        drhoi = rhoi * acc_rho
        dTb = Ti - M.T_ref
        f0 = a0 / mi + gravity[0] + buoyancy[0] * dTb
        f1 = a1 / mi + gravity[1] + buoyancy[1] * dTb
        f2 = a2 / mi + g2 + b2 * dTb
        if biphase:
            q0, q1, q2 = surface_force(i, P, L, M, O)
            sharpness, Vm = M.sharpness, V[i] / mi
            f0 += q0 - sharpness * th0 / mi + O.vjump[i, 0] * Vm
            f1 += q1 - sharpness * th1 / mi + O.vjump[i, 1] * Vm
            f2 += q2 - sharpness * th2 / mi + (O.vjump[i, 2] * Vm if d > 2 else 0.0)
        heavy = M.rho0_ph[phi] / M.rho0_ph[0]
        h0, h1, h2 = -s0 / mi * heavy, -s1 / mi * heavy, -s2 / mi * heavy
    if do_energy:
        # one phase: the mean of equal conductivities is the conductivity itself
        dTi = kappai * acc_T / (mi * M.cp_ph[phi])
    return drhoi, f0, f1, f2, dTi, h0, h1, h2


@njit(inline="always", cache=True)
def rates_item(k, items, P, L, M, O):
    """Stage rates at particle items[k]: the body of its CPU loop and of its GPU kernel."""
    drho, dv, dT, dshift = O.drho, O.dv, O.dT, O.dshift
    d = value(M.dim)
    do_flow, do_energy = value(M.flow) > 0, value(M.energy) > 0
    i = items[k]
    drhoi, f0, f1, f2, dTi, h0, h1, h2 = rates_at(i, P, L, M, O)
    if do_flow:
        drho[i] = drhoi
        dv[i, 0] = f0
        dv[i, 1] = f1
        dshift[i, 0] = h0
        dshift[i, 1] = h1
        if d > 2:
            dv[i, 2] = f2
            dshift[i, 2] = h2
    if do_energy:
        dT[i] = dTi


@njit(cache=True, _nrt=False)
def rates_span(c, items, P, L, M, O):
    for k in range(SPAN * c, min(SPAN * c + SPAN, items.shape[0])):
        rates_item(k, items, P, L, M, O)


@njit(parallel=True, cache=True)
def rates(items, P, L, M, O):
    for c in prange(spans(items)):
        rates_span(np.int64(c), items, P, L, M, O)


@njit(inline="always", cache=True)
def surface_stress_dot(i, P, M, e0, e1, e2, d):
    """Pi_i . e for the surface stress Pi = sigma (I - n n)|grad C| of particle i (Lafaurie et al.
    1994; Hu & Adams 2006), sigma = sigma0 + sigma_T (T_i - T_ref): its divergence is the CSF
    force and the Marangoni stress together, and as a pair sum it conserves momentum pair by pair.
    The part sigma_T (T_i - T_ref), whose variation along the interface is the Marangoni stress,
    takes the phase's share of it (M.marangoni_ph); its normal force keeps its total."""
    gc = P.gc
    c0, c1, c2 = gc[i, 0], gc[i, 1], comp(gc, i, 2, d)
    g2 = c0 * c0 + c1 * c1 + c2 * c2
    if g2 == 0.0:
        return 0.0, 0.0, 0.0
    w = (M.sigma0 + M.sigma_T * (P.T[i] - M.T_ref) * M.marangoni_ph[P.phase[i]]) / math.sqrt(g2)
    ce = c0 * e0 + c1 * e1 + c2 * e2
    return w * (g2 * e0 - c0 * ce), w * (g2 * e1 - c1 * ce), w * (g2 * e2 - c2 * ce)


@njit(inline="always", cache=True)
def surface_force(i, P, L, M, O):
    """The surface force per unit mass on fluid particle i of a bi-phase case, in the form of
    numerics.surface_force: CSF with the Marangoni stress (csf; per unit mass as the pressure
    term has it, V_i / m_i: with 1 / rho_i the drop's compression, rho / rho0 = 1 + dp / (rho c^2),
    would weaken the force against it), or the divergence of the surface stress."""
    mi = P.m[i]
    if value(M.surf_form) == SURF_STRESS:
        q0, q1, q2 = surface_stress_force(i, P, L, M)
        return q0 / mi, q1 / mi, q2 / mi
    return csf(i, P, M, O, mi / P.V[i])


@njit(inline="always", cache=True)
def surface_stress_force(i, P, L, M):
    """The surface force on fluid particle i as the divergence of the surface stress,
    sum_j (V_i^2 Pi_i + V_j^2 Pi_j) . grad_i W_ij over its fluid neighbours (Pi_i alone against
    the walls, which carry none): the same pair form as the pressure's, so that pair by pair the
    force on i is minus that on j and the interface exerts no net force on the fluid.  A
    separate pass over the neighbours: only the particles within a kernel support of the colour
    band have work in it."""
    x, V, gc, kind = P.x, P.V, P.gc, P.kind
    d, kid = value(M.dim), value(M.kernel)
    hinv = 1.0 / L.h
    eps2 = EPS2_OVER_H2 * L.h * L.h
    xi0, xi1, xi2 = x[i, 0], x[i, 1], comp(x, i, 2, d)
    e0 = e1 = e2 = 0.0      # sum_j V_j^2 Pi_j . grad W
    w0 = w1 = w2 = 0.0      # sum_j grad W (what Pi_i multiplies; only where it is not 0)
    band = gc[i, 0] != 0.0 or gc[i, 1] != 0.0 or comp(gc, i, 2, d) != 0.0
    for k in range(L.start[i], L.start[i] + L.n_near[i]):
        j = L.near[k]
        own = kind[j] == FLUID and (gc[j, 0] != 0.0 or gc[j, 1] != 0.0 or comp(gc, j, 2, d) != 0.0)
        if own or band:
            d0, d1, d2, rr = separation(x, xi0, xi1, xi2, j, d)
            fij = gradient_factors(kid, rr, hinv, L.s, eps2)[0]
            g0, g1, g2 = fij * d0, fij * d1, fij * d2
            w0 += g0
            w1 += g1
            w2 += g2
            if own:
                q0, q1, q2 = surface_stress_dot(j, P, M, g0, g1, g2, d)
                Vj2 = V[j] * V[j]
                e0 += Vj2 * q0
                e1 += Vj2 * q1
                e2 += Vj2 * q2
    Vi2 = V[i] * V[i]
    q0, q1, q2 = surface_stress_dot(i, P, M, w0, w1, w2, d)
    return Vi2 * q0 + e0, Vi2 * q1 + e1, Vi2 * q2 + e2


@njit(inline="always", cache=True)
def csf(i, P, M, O, rhoi):
    """The surface force per unit mass on particle i: CSF (eq. 6) with sigma(T) of eq. (11) plus
    the Marangoni stress (I - n n) sigma_T grad T, both times |grad C_i| / rho_i, rho_i = m_i / V_i,
    the Marangoni stress times the phase's share of it (M.marangoni_ph)."""
    gc, gT, d = P.gc, O.gT, value(M.dim)
    sigma_T = M.sigma_T
    c0, c1, c2 = gc[i, 0], gc[i, 1], comp(gc, i, 2, d)
    g = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    if g == 0.0:
        return 0.0, 0.0, 0.0
    sig = M.sigma0 + sigma_T * (P.T[i] - M.T_ref)
    k = sig * O.curv[i] / rhoi
    q0, q1, q2 = k * c0, k * c1, k * c2
    if sigma_T != 0.0:
        n0, n1, n2 = c0 / g, c1 / g, c2 / g
        t0, t1, t2 = gT[i, 0], gT[i, 1], comp(gT, i, 2, d)
        tn = t0 * n0 + t1 * n1 + t2 * n2
        m = sigma_T * g * M.marangoni_ph[P.phase[i]] / rhoi
        q0 += m * (t0 - tn * n0)
        q1 += m * (t1 - tn * n1)
        q2 += m * (t2 - tn * n2)
    return q0, q1, q2
