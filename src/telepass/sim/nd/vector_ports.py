"""The per-port and two-layer passivity controllers on 3-vectors, for `tdpc.energy = "total"`:
one observer per port on the power F . v, its force cut along the force's own direction.

The 1-DOF forms and why they are passive are in `telepass.sim.ports` and `telepass.sim.tanks`;
nd-spec.md "Command" fixes the vector forms. A site predicts the next period's mean velocity
under a force F' as v_next + R (F' - F_before), with R = 0.5 T M^-1 (a 9-tuple, row-major; for a
per-axis device the diagonal R_ii = 0.5 T / M_ii, `diagonal_reach`). Its predicted output over
the next period, with the same margin of error sigma (m/s) in every direction, is at most
g(F') T, where

    g(F') = F' . b + CUT_REACH F'^T R F' + sigma |F'|,     b = v_next - R F_before.

Since R is positive semi-definite and CUT_REACH >= 1, g bounds the plain prediction
F' . (v_next + R (F' - F_before)) + sigma |F'| from above (as `fit_output`'s bound does). The cut
(`fit_vec`) keeps F when g(F) <= max(margin, 0) / T, else scales F towards 0 along its own
direction u = F / |F|: on that ray g(t u) = t (b_u + sigma) + a_u t^2, with b_u = u . b and
a_u = CUT_REACH u^T R u >= 0, is convex in t >= 0 with g(0) = 0, so the t that fit form an
interval [0, root] and the cut force is min(|F|, root) u, root from the 1-DOF `_root`. The
predicted output then fits the margin, and the port's observer (`observe`, on the held force's
eq. (7) energy) pays for the prediction's errors beyond sigma as in 1-DOF (`unpaid`). Scaling
along u rather than taking the nearest fitting force keeps the direction the controller wants
(the cut only takes force away) and commutes with rotations when R is isotropic.

What reduces to 1-DOF: for every vector argument along one axis (the other components exactly
0.0) each function here returns the 1-DOF function's value on that axis bit for bit, with 0.0
on the others: the sums are x, y, z from the x term (`telepass.sim.nd.vec`), u = +-1 exactly,
and each expression keeps the 1-DOF order of operations. That is what makes the x rows of a
3-DOF run along x equal the 1-DOF run.

Deviation from the brief, stated: `slave_correction_nd` takes the sensitivity S as well as its
inverse, because the 1-DOF correction divides by the sensitivity ((F - target) / s) and
multiplying by 1/s is not the same float; a diagonal S is divided per axis, a full one uses
S_inv.
"""

from __future__ import annotations

from numba import njit

from telepass.sim.jit import JIT
from telepass.sim.nd.vec import ZERO, add, dot, is_diagonal, matvec, norm, sub
from telepass.sim.ports import CUT_REACH, PREDICTION_MEMORY, _root, closing_energy, drift_energy
from telepass.sim.tdpc import modulated_damping


@njit(**JIT, inline="always")
def diagonal_reach(T, M):
    """R = 0.5 T M^-1 of a per-axis device (masses M, a 3-tuple) as a 9-tuple, each diagonal
    entry 0.5 T / M_i as the 1-DOF sites compute `reach`."""
    return (0.5 * T / M[0], 0.0, 0.0, 0.0, 0.5 * T / M[1], 0.0, 0.0, 0.0, 0.5 * T / M[2])


@njit(**JIT, inline="always")
def predicted_velocity_nd(v, v_prev):
    """2 v - v_prev per axis (`predicted_velocity`)."""
    return (2.0 * v[0] - v_prev[0], 2.0 * v[1] - v_prev[1], 2.0 * v[2] - v_prev[2])


@njit(**JIT, inline="always")
def _terms(v_next, F_before, reach):
    """(b, A) of the bound: b = v_next - R F_before, A = CUT_REACH R (9-tuple)."""
    A = (CUT_REACH * reach[0], CUT_REACH * reach[1], CUT_REACH * reach[2],
         CUT_REACH * reach[3], CUT_REACH * reach[4], CUT_REACH * reach[5],
         CUT_REACH * reach[6], CUT_REACH * reach[7], CUT_REACH * reach[8])
    return sub(v_next, matvec(reach, F_before)), A


@njit(**JIT, inline="always")
def _quadratic(F, b, A):
    """F . b + F^T A F, per axis F_i (b_i + (A F)_i) summed x, y, z (1-DOF: F (b + a F))."""
    return dot(F, add(b, matvec(A, F)))


@njit(**JIT, inline="always")
def _along(R, u):
    """u^T R u as sum_i sum_j (u_i u_j) R_ij, x, y, z: for a diagonal R the spec's
    sum_i (u_i u_i) R_ii bit for bit (the zero terms add exactly)."""
    return ((((u[0] * u[0]) * R[0] + (u[0] * u[1]) * R[1]) + (u[0] * u[2]) * R[2])
            + (((u[1] * u[0]) * R[3] + (u[1] * u[1]) * R[4]) + (u[1] * u[2]) * R[5])
            + (((u[2] * u[0]) * R[6] + (u[2] * u[1]) * R[7]) + (u[2] * u[2]) * R[8]))


@njit(**JIT, inline="always")
def _fit(F, b, A, R, allowed, sigma):
    """`fit_vec` on its bound's terms (`_terms`: b, A = CUT_REACH R) and
    allowed = max(margin, 0) / T."""
    size = norm(F)
    if _quadratic(F, b, A) + sigma * size <= allowed or size == 0.0:
        return F
    u = (F[0] / size, F[1] / size, F[2] / size)
    a_u = CUT_REACH * _along(R, u)
    t = min(size, _root(a_u, dot(u, b) + sigma, allowed))
    return (u[0] * t, u[1] * t, u[2] * t)


@njit(**JIT)
def fit_vec(F, v_next, T, margin, F_before, reach, sigma):
    """The force F, or F scaled towards 0 along its direction, whose predicted output over the
    next period g(F') T (the module docstring) is at most max(margin, 0): the vector
    `fit_output`. `reach` is R = 0.5 T M^-1 (9-tuple), `sigma` the prediction's error
    (`prediction_error_nd`)."""
    b, A = _terms(v_next, F_before, reach)
    return _fit(F, b, A, reach, max(margin, 0.0) / T, sigma)


@njit(**JIT)
def master_force_nd(F, v, v_next, T, margin, harvest, alpha, d_max, F_before, reach, sigma,
                    ahead):
    """The master's passivity-controlled force for the next period (`master_force` per port).

    The harvest damper acts on each axis of the velocity estimate v with
    d_i = min(eq. (16) on `harvest` + ahead_i, d_max) (`ahead` per axis, `harvest_ahead`);
    then `fit_vec` keeps the predicted output within `margin` (the caller passes
    `spendable(margin, T)`, as in 1-DOF).
    """
    d = modulated_damping(harvest, alpha, d_max)
    wanted = (F[0] - min(d + ahead[0], d_max) * v[0], F[1] - min(d + ahead[1], d_max) * v[1],
              F[2] - min(d + ahead[2], d_max) * v[2])
    return fit_vec(wanted, v_next, T, margin, F_before, reach, sigma)


@njit(**JIT)
def slave_correction_nd(F, v_next, T, margin, S, S_inv, F_before, reach, sigma):
    """(force, extra velocity correction of the reference, refused energy J) of the slave's
    admittance-type controller (`slave_correction` per port).

    The force is `fit_vec`'s; the refused energy T (g(F) - g(target)) is the predicted output
    the cut did not allow; the correction c = S^-1 (F - target) changes the reference's
    velocity so that the command becomes the target (S = G_s,qm T + G_s,vm, 9-tuple: the
    slave rows' sensitivity to the master's motion). A diagonal S is divided per axis (an axis
    with S_ii = 0 gets no correction), a full one multiplies by `S_inv`. S = 0 (no reference to
    correct): F unchanged, as in 1-DOF.
    """
    if is_diagonal(S) and S[0] == 0.0 and S[4] == 0.0 and S[8] == 0.0:
        return F, ZERO, 0.0
    b, A = _terms(v_next, F_before, reach)
    target = _fit(F, b, A, reach, max(margin, 0.0) / T, sigma)
    if target[0] == F[0] and target[1] == F[1] and target[2] == F[2]:
        return F, ZERO, 0.0  # nothing cut: no rounding of the difference booked as refused
    refused = T * (_quadratic(F, b, A) + sigma * norm(F) - _quadratic(target, b, A)
                   - sigma * norm(target))
    cut = sub(F, target)
    if is_diagonal(S):
        c = (cut[0] / S[0] if S[0] != 0.0 else 0.0, cut[1] / S[4] if S[4] != 0.0 else 0.0,
             cut[2] / S[8] if S[8] != 0.0 else 0.0)
    else:
        c = matvec(S_inv, cut)
    return target, c, refused


@njit(**JIT)
def tank_force_nd(F, d, v, v_next, T, H, floor, F_before, reach):
    """Two-layer step 7 (`tank_force`): (force to hold, the tank-level damper's part of it).

    F - d v is cut by `fit_vec` (no sigma) so that its predicted output is at most H - floor;
    the damper's part is -d v scaled as the sum was, |held| / |F - d v| (the cut keeps the
    direction).
    """
    wanted = (F[0] - d * v[0], F[1] - d * v[1], F[2] - d * v[2])
    held = fit_vec(wanted, v_next, T, H - floor, F_before, reach, 0.0)
    size = norm(wanted)
    if size == 0.0:
        return held, ZERO
    share = norm(held) / size
    return held, ((-d * v[0]) * share, (-d * v[1]) * share, (-d * v[2]) * share)


@njit(**JIT, inline="always")
def prediction_error_nd(v, v_pred, sigma, T):
    """sigma after the period (`prediction_error`) with the norm |v - v_pred| of the miss."""
    return max(2.0 * norm(sub(v, v_pred)), sigma * (1.0 - T / PREDICTION_MEMORY))


@njit(**JIT, inline="always")
def closing_energy_nd(dF, stiffness, B, M, K_d):
    """What closing the drift costs (`closing_energy`), summed over the axes x, y, z: per axis
    its position force dF_i, stiffness -g_qs,i, damping B_i, mass M_i; K_d the drift gain."""
    return (closing_energy(dF[0], stiffness[0], B[0], M[0], K_d)
            + closing_energy(dF[1], stiffness[1], B[1], M[1], K_d)
            + closing_energy(dF[2], stiffness[2], B[2], M[2], K_d))


@njit(**JIT, inline="always")
def drift_energy_nd(F_nominal, F_reference, stiffness):
    """The drift spring's energy (`drift_energy`), summed over the axes x, y, z."""
    return (drift_energy(F_nominal[0], F_reference[0], stiffness[0])
            + drift_energy(F_nominal[1], F_reference[1], stiffness[1])
            + drift_energy(F_nominal[2], F_reference[2], stiffness[2]))
