"""Stage number density: V_i = 1 / sum_j W_ij and the EOS (eq. 4) for fluid; the list of the
neighbours within the support, which the later stages of the evaluation take."""
import math

from mpsph.core.static import njit, value
from mpsph.sph.eos import eos
from mpsph.sph.kernels import w as kw
from mpsph.sph.loops import Loop
from mpsph.sph.vectors import comp, separation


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


number_density = Loop(number_density_item)
