"""The equation of state (paper eq. 4) and its inverse, from +, -, * and / alone so that the CPU
and the GPU round alike."""
from mpsph.core.static import njit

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
