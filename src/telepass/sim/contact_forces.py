"""Contact forces of unilateral walls on the slave: compiled functions on n-vectors (n = dof).

A wall (`telepass.config.environment`) has a penetration d (> 0 exactly while the slave is
inside it) and an outward unit normal n there. Its force on the slave at q, moving at v:

- normal: F_n = max(K d - B (n . v), 0) n while d > 0, else 0: a spring-damper that pushes and
  never pulls (the paper's F_e = K_e (q_w - q_s) in 1-DOF, clipped at zero);
- friction, while d > 0, against the tangential velocity v_t = v - (n . v) n:
  F_t = -(B_t + mu_c F_n tanh(|v_t| / v_eps) / |v_t|) v_t. Viscous B_t, and Coulomb mu_c F_n
  regularised by tanh: well below v_eps it is a viscous friction of mu_c F_n / v_eps, at v_eps
  it is tanh(1) = 76 % of mu_c F_n, from 3 v_eps on within 0.5 % of it. F_t . v = F_t . v_t
  <= 0: friction only dissipates; the spring stores 1/2 K d^2 (`spring_energy`).

Vectors are 1-D arrays (or tuples) of n floats; a function that returns a vector writes it into
`out` (length n), so that a kernel keeps its buffers and allocates nothing per RK4 stage. The
`...3` forms (`wall_force3`, `plane_force3`) take and return 3-tuples instead, for the n-DOF
plant (`telepass.sim.nd.plant`), whose RK4 stages live in registers; a unit test holds them
equal to the buffer forms.

A wall's row in a wall table (`wall_table`: one row per wall, `WALL_WIDTH` columns, vectors
padded to 3) is read by `wall_force`; its stiffness at time t comes from its segments beside
the table (`telepass.sim.models.stiffness_at`).

The 1-DOF kernel (`telepass.sim.plant`) calls `plane_force_1d`, the scalar specialisation of
the normal force for a plane of normal +1 or -1: in 1-DOF the tangential space is empty
(friction is 0) and the only walls are such planes (`telepass.config.environment.check_dof`);
the scalar form needs no buffer inside the RK4 stages, and for normal +1 computes the same
operations as the paper's wall in the same order, so the paper run stays bit for bit (a unit
test checks it equals the n-vector form for n = 1).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from telepass.sim.jit import JIT

PLANE, BOX, SPHERE = 0, 1, 2
KINDS = {"plane": PLANE, "box": BOX, "sphere": SPHERE}
# Columns of a wall row: kind, damping B (Ns/m), viscous friction B_t (Ns/m), Coulomb
# coefficient mu_c, regularisation velocity v_eps (m/s), scalar s (plane: offset, sphere:
# radius), vector a (plane: normal, box/sphere: centre), vector b (box: half extents)
W_KIND, W_DAMPING, W_VISCOUS, W_COULOMB, W_VEPS, W_SCALAR, W_A, W_B = 0, 1, 2, 3, 4, 5, 6, 9
WALL_WIDTH = 12


@njit(**JIT, inline="always")
def normal_force(K, B, d, v_n):
    """Magnitude of the unilateral spring-damper: K d - B v_n while d > 0, never below 0."""
    if d <= 0.0:
        return 0.0
    F = K * d - B * v_n
    return F if F > 0.0 else 0.0


@njit(**JIT, inline="always")
def plane_force_1d(sign, offset, K, B, q, v):
    """1-DOF force of the plane of normal `sign` (+1 or -1) at `offset`: `sign` F_n with
    d = offset - sign q (for sign +1 the paper's wall at q_w = offset)."""
    F = normal_force(K, B, offset - sign * q, sign * v)
    return sign * F if F > 0.0 else 0.0


@njit(**JIT)
def spring_energy(K, d):
    """Energy stored in the wall's spring at penetration d: 1/2 K d^2 inside, 0 outside."""
    return 0.5 * K * d * d if d > 0.0 else 0.0


@njit(**JIT)
def dot(a, b):
    acc = 0.0
    for i in range(len(b)):
        acc += a[i] * b[i]
    return acc


@njit(**JIT)
def plane_penetration(normal, offset, q, n_out):
    """d = offset - n . q of the half-space n . q < offset; `n_out` = n."""
    for i in range(len(q)):
        n_out[i] = normal[i]
    return offset - dot(normal, q)


@njit(**JIT)
def box_penetration(centre, half, q, n_out):
    """d of the solid box: the depth below its nearest face, min_i (h_i - |q_i - c_i|)
    (> 0 inside; <= 0 outside, where it is no distance); `n_out`: that face's outward
    normal (the first such axis on a tie, + at the centre)."""
    best, axis = math.inf, 0
    for i in range(len(q)):
        depth = half[i] - abs(q[i] - centre[i])
        if depth < best:
            best, axis = depth, i
    for i in range(len(q)):
        n_out[i] = 0.0
    n_out[axis] = -1.0 if q[axis] < centre[axis] else 1.0
    return best


@njit(**JIT)
def sphere_penetration(centre, radius, q, n_out):
    """d = radius - |q - c| of the solid ball; `n_out` = (q - c) / |q - c| (the first axis
    at the centre, where every direction is as near)."""
    r = 0.0
    for i in range(len(q)):
        r += (q[i] - centre[i]) ** 2
    r = math.sqrt(r)
    for i in range(len(q)):
        n_out[i] = (q[i] - centre[i]) / r if r > 0.0 else (1.0 if i == 0 else 0.0)
    return radius - r


@njit(**JIT)
def penetration(row, q, n_out):
    """d and (in `n_out`) the outward normal of the wall of table row `row` at q."""
    n = len(q)
    kind = int(row[W_KIND])
    a = row[W_A:W_A + n]
    if kind == PLANE:
        return plane_penetration(a, row[W_SCALAR], q, n_out)
    if kind == BOX:
        return box_penetration(a, row[W_B:W_B + n], q, n_out)
    return sphere_penetration(a, row[W_SCALAR], q, n_out)


@njit(**JIT)
def friction_force(B_t, mu_c, v_eps, F_n, normal, v, out):
    """Add the friction -(B_t + mu_c F_n tanh(|v_t| / v_eps) / |v_t|) v_t to `out`; v_t is
    v without its part along the unit `normal`. (At v_t = 0 the limit mu_c F_n / v_eps of the
    factor multiplies a zero v_t.)"""
    v_n = dot(normal, v)
    speed = 0.0
    for i in range(len(v)):
        speed += (v[i] - v_n * normal[i]) ** 2
    factor = friction_factor(B_t, mu_c, v_eps, F_n, math.sqrt(speed))
    for i in range(len(v)):
        out[i] -= factor * (v[i] - v_n * normal[i])


@njit(**JIT, inline="always")
def friction_factor(B_t, mu_c, v_eps, F_n, speed):
    """B_t + mu_c F_n tanh(speed / v_eps) / speed: the friction per m/s of tangential speed
    (at speed 0 its limit, mu_c F_n / v_eps, multiplies a zero v_t)."""
    return B_t + mu_c * F_n * (math.tanh(speed / v_eps) / speed if speed > 0.0 else 1.0 / v_eps)


@njit(**JIT)
def wall_force(row, K, q, v, normal, out):
    """Add the force of the wall of table row `row` (stiffness K now) on the slave at q, v to
    `out`: normal spring-damper and friction, 0 out of contact. `normal` (length n) is a
    buffer it writes the normal into. Returns (d, F_n)."""
    d = penetration(row, q, normal)
    if d <= 0.0:
        return d, 0.0
    F_n = normal_force(K, row[W_DAMPING], d, dot(normal, v))
    for i in range(len(q)):
        out[i] += F_n * normal[i]
    friction_force(row[W_VISCOUS], row[W_COULOMB], row[W_VEPS], F_n, normal, v, out)
    return d, F_n


@njit(**JIT)
def total_force(table, stiffnesses, q, v, normal, out):
    """`out` = the force of every wall of `table` (stiffness now: `stiffnesses[w]`) at q, v."""
    for i in range(len(q)):
        out[i] = 0.0
    for w in range(table.shape[0]):
        wall_force(table[w], stiffnesses[w], q, v, normal, out)


@njit(**JIT, inline="always")
def dot3(a, b):
    """a . b of two 3-vectors (tuples), summed x, y, z as `dot` does."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**JIT, inline="always")
def plane_force3(normal, offset, K, B, q, v):
    """The spring-damper of the plane n . q < offset on the 3-vectors q, v (tuples), no
    friction (the paper's wall in n-D): F_n n. For n = (1, 0, 0) and q, v on the x axis it is
    `plane_force_1d`'s force of sign +1 on x, bit for bit (0 n_y q_y and 0 n_z q_z add 0)."""
    F_n = normal_force(K, B, offset - dot3(normal, q), dot3(normal, v))
    return F_n * normal[0], F_n * normal[1], F_n * normal[2]


@njit(**JIT, inline="always")
def penetration3(row, q):
    """`penetration` on a 3-vector q (a tuple), returning (d, the normal as a 3-tuple): no
    buffer, for RK4 stages kept in registers. Same operations in the same order."""
    kind = int(row[W_KIND])
    a = (row[W_A], row[W_A + 1], row[W_A + 2])
    if kind == PLANE:
        return row[W_SCALAR] - dot3(a, q), a
    if kind == BOX:
        best, axis = row[W_B] - abs(q[0] - a[0]), 0  # the first of the nearest faces
        depth = row[W_B + 1] - abs(q[1] - a[1])
        if depth < best:
            best, axis = depth, 1
        depth = row[W_B + 2] - abs(q[2] - a[2])
        if depth < best:
            best, axis = depth, 2
        side = -1.0 if q[axis] < a[axis] else 1.0
        return best, (side if axis == 0 else 0.0, side if axis == 1 else 0.0,
                      side if axis == 2 else 0.0)
    r = math.sqrt((q[0] - a[0]) ** 2 + (q[1] - a[1]) ** 2 + (q[2] - a[2]) ** 2)
    if r > 0.0:
        return row[W_SCALAR] - r, ((q[0] - a[0]) / r, (q[1] - a[1]) / r, (q[2] - a[2]) / r)
    return row[W_SCALAR] - r, (1.0, 0.0, 0.0)


@njit(**JIT, inline="always")
def wall_force3(row, K, q, v):
    """`wall_force` on 3-vectors (tuples): the force (a 3-tuple) of table row `row` at
    stiffness K on the slave at q, v; (0, 0, 0) out of contact."""
    d, n = penetration3(row, q)
    if d <= 0.0:
        return 0.0, 0.0, 0.0
    v_n = dot3(n, v)
    F_n = normal_force(K, row[W_DAMPING], d, v_n)
    t = (v[0] - v_n * n[0], v[1] - v_n * n[1], v[2] - v_n * n[2])
    f = friction_factor(row[W_VISCOUS], row[W_COULOMB], row[W_VEPS], F_n,
                        math.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2))
    return F_n * n[0] - f * t[0], F_n * n[1] - f * t[1], F_n * n[2] - f * t[2]


def wall_row(wall) -> np.ndarray:
    """The table row of a wall record (`telepass.config.environment`)."""
    row = np.zeros(WALL_WIDTH)
    row[W_KIND] = KINDS[wall.type]
    row[W_DAMPING], row[W_VISCOUS] = wall.damping, wall.friction_viscous
    row[W_COULOMB], row[W_VEPS] = wall.friction_coulomb, wall.friction_velocity
    if wall.type == "plane":
        row[W_SCALAR] = wall.offset
        row[W_A:W_A + len(wall.normal)] = wall.normal
    else:
        row[W_A:W_A + len(wall.centre)] = wall.centre
        if wall.type == "box":
            row[W_B:W_B + len(wall.half_extents)] = wall.half_extents
        else:
            row[W_SCALAR] = wall.radius
    return row


def wall_table(walls) -> np.ndarray:
    """(walls, WALL_WIDTH) rows of the wall records `walls`."""
    return np.array([wall_row(w) for w in walls]).reshape(len(walls), WALL_WIDTH)
