"""The array namespace the CPU backend builds the vehicle kernels with: numba scalar math.

:func:`maya_mj.vehicle.dynamics.make_vehicle_step` is written against an ``xp`` with
numpy's names. Under numba, ``numpy.where`` on scalars returns a 0-d array (a heap
allocation per call), so the CPU backend passes this module instead: the same names as plain
scalar functions, which numba inlines into branch-free code.
"""

from __future__ import annotations

import math

import numba

# The kernels may branch on a value here (a Python ``if``), which JAX's tracing cannot.
BRANCHES = True


@numba.njit(inline="always")
def where(condition, a, b):
    return a if condition else b


@numba.njit(inline="always")
def minimum(a, b):
    return a if a < b else b


@numba.njit(inline="always")
def maximum(a, b):
    return a if a > b else b


@numba.njit(inline="always")
def abs(x):  # noqa: A001 - numpy's name, which the kernels use
    return -x if x < 0 else x


@numba.njit(inline="always")
def sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


# The transcendental functions are the math module's, which numba compiles natively.
sqrt = math.sqrt
exp = math.exp
sin = math.sin
cos = math.cos
tan = math.tan
arctan = math.atan
floor = math.floor  # an integer under numba, as int32 below makes one for JAX


@numba.njit(inline="always")
def int32(x):
    """The index of a float into a small table (numpy's name, as the kernels call it on
    ``jax.numpy`` too, where int32 is an integer in either of JAX's precisions)."""
    return int(x)
