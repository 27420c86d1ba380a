"""The 3-vector helpers of the n-DOF sites (telepass.sim.nd.vec), on hand-computed values and,
along one axis, against the 1-DOF operations bit for bit."""

import math

from hypothesis import given
from hypothesis import strategies as st

from telepass.sim.nd.vec import (
    add,
    diagonal,
    dot,
    is_diagonal,
    matvec,
    mul,
    norm,
    saturate_nd,
    scale,
    sub,
)
from telepass.sim.sites import saturate

INF = math.inf
# magnitudes whose squares neither underflow nor overflow (vec's docstring)
value = st.floats(min_value=1e-150, max_value=1e150) | st.floats(min_value=-1e150,
                                                                   max_value=-1e-150)


def along(axis, x):
    return tuple(x if i == axis else 0.0 for i in range(3))


def test_hand_values():
    a, b = (1.0, -2.0, 3.0), (4.0, 0.5, -1.0)
    assert dot(a, b) == 4.0 - 1.0 - 3.0
    assert norm((3.0, 4.0, 12.0)) == 13.0  # 9 + 16 + 144 = 169
    assert add(a, b) == (5.0, -1.5, 2.0)
    assert sub(a, b) == (-3.0, -2.5, 4.0)
    assert scale(a, 2.0) == (2.0, -4.0, 6.0)
    assert mul(a, b) == (4.0, -1.0, -3.0)
    # rows (1 2 0), (0 1 0), (-1 0 3) times a: (1 - 4, -2, -1 + 9)
    assert matvec((1.0, 2.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 3.0), a) == (-3.0, -2.0, 8.0)
    assert matvec(diagonal((2.0, 3.0, 4.0)), a) == (2.0, -6.0, 12.0)
    assert is_diagonal(diagonal((2.0, 3.0, 4.0)))
    assert not is_diagonal((1.0, 0.0, 0.0, 0.0, 1.0, 1e-300, 0.0, 0.0, 1.0))


def test_the_actuator_limit_per_axis_then_on_the_norm():
    limits = (1.0, 2.0, INF)
    assert saturate_nd((3.0, -5.0, 7.0), limits, INF) == (1.0, -2.0, 7.0)
    # (6, 8, 0) has norm 10; limit 5: halved, direction kept
    assert saturate_nd((6.0, 8.0, 0.0), (INF, INF, INF), 5.0) == (3.0, 4.0, 0.0)
    # both: (3, 4, 0) after the per-axis limit, norm 5 within a norm limit of 5
    assert saturate_nd((3.0, 9.0, 0.0), (INF, 4.0, INF), 5.0) == (3.0, 4.0, 0.0)
    assert saturate_nd((0.5, 0.5, 0.5), (1.0, 1.0, 1.0), INF) == (0.5, 0.5, 0.5)


@given(value, value, st.sampled_from((0, 1, 2)), st.just(0.0) | st.floats(1e-6, 1e6))
def test_along_one_axis_the_1dof_operations_bit_for_bit(x, y, axis, limit):
    a, b = along(axis, x), along(axis, y)
    assert dot(a, b) == x * y
    assert norm(a) == abs(x)
    assert add(a, b)[axis] == x + y and sub(a, b)[axis] == x - y
    assert saturate_nd(a, along(axis, limit), INF)[axis] == saturate(x, limit)
    # a norm limit acts on one axis as the per-axis one: (x / |x|) limit = +-limit exactly
    assert saturate_nd(a, (INF, INF, INF), limit) == along(axis, saturate(x, limit))
