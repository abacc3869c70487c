"""Vector and matrix arithmetic of the pair loops, carried as scalars so that 2D and 3D share
one loop (the third component 0 in 2D) and a body allocates nothing."""
from mpsph.core.static import njit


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
