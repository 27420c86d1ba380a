"""Compiled 3-vector helpers of the n-DOF sites, on tuples: dot, norm, sums, per-axis products,
3x3 products, the actuator limit.

A vector is a 3-tuple of floats (x, y, z), a 3x3 matrix a 9-tuple, row-major: compiled callers
keep them in registers, and no call allocates an array. Sums over axes are taken in the order
x, y, z starting from the x term (`(a_x + a_y) + a_z`, nd-spec.md "Notation"), so that for a
vector along one axis (the others exactly 0.0) every result is the 1-DOF operation's bit for
bit: `x + 0.0 == x`, `0.0 * y == 0.0` for finite y. The norm is `sqrt(u . u)`; along one axis
it is `abs(u_i)` exactly when u_i^2 neither underflows nor overflows (1.5e-154 < |u_i| <
1.3e154: the correctly rounded square root of a correctly rounded square is exact in binary).
"""

from __future__ import annotations

import math

from numba import njit

from telepass.sim.jit import JIT
from telepass.sim.sites import saturate

ZERO = (0.0, 0.0, 0.0)


@njit(**JIT, inline="always")
def dot(a, b):
    """a . b, summed x, y, z."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**JIT, inline="always")
def norm(a):
    """|a| = sqrt(a . a)."""
    return math.sqrt(dot(a, a))


@njit(**JIT, inline="always")
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**JIT, inline="always")
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**JIT, inline="always")
def scale(a, s):
    """a times the scalar s, per axis (a_i s)."""
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(**JIT, inline="always")
def mul(a, b):
    """The per-axis product (a_i b_i): a diagonal matrix, given by its diagonal a, times b."""
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


@njit(**JIT, inline="always")
def matvec(A, b):
    """The 3x3 matrix A (9-tuple, row-major) times b, each row summed x, y, z."""
    return (A[0] * b[0] + A[1] * b[1] + A[2] * b[2],
            A[3] * b[0] + A[4] * b[1] + A[5] * b[2],
            A[6] * b[0] + A[7] * b[1] + A[8] * b[2])


@njit(**JIT, inline="always")
def diagonal(d):
    """The 9-tuple of the diagonal matrix with diagonal d."""
    return (d[0], 0.0, 0.0, 0.0, d[1], 0.0, 0.0, 0.0, d[2])


@njit(**JIT, inline="always")
def is_diagonal(A):
    """True when every off-diagonal entry of the 9-tuple A is exactly 0."""
    return (A[1] == 0.0 and A[2] == 0.0 and A[3] == 0.0 and A[5] == 0.0 and A[6] == 0.0
            and A[7] == 0.0)


@njit(**JIT, inline="always")
def saturate_nd(F, max_force, max_force_norm):
    """The actuator limit: each axis clipped to its `max_force` (1-DOF `saturate`), then, when
    |F| exceeds `max_force_norm`, F scaled to that norm along its direction, (F_i / |F|) limit
    (on one axis exactly +-limit, the 1-DOF `saturate`'s value). inf: no limit (per axis, or
    on the norm)."""
    held = (saturate(F[0], max_force[0]), saturate(F[1], max_force[1]),
            saturate(F[2], max_force[2]))
    size = norm(held)
    if size > max_force_norm:
        return ((held[0] / size) * max_force_norm, (held[1] / size) * max_force_norm,
                (held[2] / size) * max_force_norm)
    return held
