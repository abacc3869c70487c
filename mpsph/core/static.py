"""Compile-time integers for the numba loops: the dimension, the kernel and the switches of a model.

numba types an array by its number of dimensions and an integer never by its value, so
value(static(n)) is a constant in the compiled code: its branches are resolved and its dead
arithmetic removed, and a loop compiles (once, then cached) for each form a run uses.  A
tuple's length would do as well but cannot travel inside a bundle into a parallel loop (numba
issue 10139).
"""
import functools

import numba
import numpy as np

# The stages' loops divide by sums over neighbours that a run gone bad can make zero.  With numpy's
# error model the quotient is inf or nan, which the stability check then reports (a field not
# finite, with the step and particle); numba's default raises ZeroDivisionError inside a parallel
# loop, which cannot pass it on: the run died of a SystemError, with no diagnosis.
# numba-cuda compiles the same items for the GPU with numpy's error model too (its default unless a
# kernel is compiled with debug=True, which mpsph's never are), so a device run stops alike.
njit = functools.partial(numba.njit, error_model="numpy")


def static(n):
    """A small non-negative integer (or a switch) as the loops see it at compile time."""
    return np.zeros((0,) * (int(n) + 1), dtype=np.int8)


@njit(inline="always", cache=True)
def value(a):
    """The integer a static() array stands for."""
    return a.ndim - 1
