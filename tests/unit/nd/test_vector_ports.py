"""The vector passivity functions of the n-DOF sites (telepass.sim.nd.vector_ports): hand-computed
2-axis cases, and along one axis the 1-DOF functions of telepass.sim.ports / tanks bit for bit."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from telepass.sim.nd.vector_ports import (
    closing_energy_nd,
    diagonal_reach,
    drift_energy_nd,
    fit_vec,
    master_force_nd,
    prediction_error_nd,
    slave_correction_nd,
    tank_force_nd,
)
from telepass.sim.ports import (
    closing_energy,
    drift_energy,
    fit_output,
    master_force,
    prediction_error,
    slave_correction,
)
from telepass.sim.tanks import tank_force

T = 1e-3
ZERO = (0.0, 0.0, 0.0)
# the hand case: masses 1 kg and 2 kg -> reach 0.5 T / M = 5e-4 and 2.5e-4 s/kg
REACH = diagonal_reach(T, (1.0, 2.0, 1.0))
F = (3.0, 4.0, 0.0)  # |F| = 5 N, u = (0.6, 0.8, 0)
F_BEFORE = (2.0, -2.0, 0.0)  # R F_before = (1e-3, -5e-4)
V_NEXT = (0.201, 0.0995, 0.0)  # so that b = v_next - R F_before = (0.2, 0.1) m/s
SIGMA = 0.05
# on the ray t u: a_u = 2 (0.36 * 5e-4 + 0.64 * 2.5e-4) = 6.8e-4, b_u + sigma = 0.2 + 0.05;
# at t = 2 N the bound is 6.8e-4 * 4 + 0.25 * 2 = 0.50272 W: that margin over T cuts F to 2 u
MARGIN = 0.50272 * T
# g(F) = F . b + 2 F^T R F + sigma |F| = 1.0 + 2 (9 * 5e-4 + 16 * 2.5e-4) + 0.25 = 1.267 W
G_F = 1.267


def test_reach_is_half_the_period_over_the_mass():
    assert REACH == (5e-4, 0.0, 0.0, 0.0, 2.5e-4, 0.0, 0.0, 0.0, 5e-4)


def test_hand_computed_cut_on_two_axes():
    cut = fit_vec(F, V_NEXT, T, MARGIN, F_BEFORE, REACH, SIGMA)
    assert cut == pytest.approx((1.2, 1.6, 0.0), rel=1e-12)
    assert cut[2] == 0.0
    # a margin of the whole g(F) T keeps F; a negative margin counts as 0
    assert fit_vec(F, V_NEXT, T, G_F * T * (1 + 1e-12), F_BEFORE, REACH, SIGMA) == F
    assert fit_vec(F, V_NEXT, T, -1.0, F_BEFORE, REACH, SIGMA) == fit_vec(
        F, V_NEXT, T, 0.0, F_BEFORE, REACH, SIGMA)


def test_hand_computed_slave_correction_on_two_axes():
    # S = diag(3, 6, 3) Ns/m: c = (F - target) / S = (1.8 / 3, 2.4 / 6, 0) = (0.6, 0.4, 0) m/s;
    # refused T (g(F) - g(target)) = 1e-3 (1.267 - 0.50272) J
    S = (3.0, 0.0, 0.0, 0.0, 6.0, 0.0, 0.0, 0.0, 3.0)
    target, c, refused = slave_correction_nd(F, V_NEXT, T, MARGIN, S, ZERO * 3, F_BEFORE,
                                             REACH, SIGMA)
    assert target == pytest.approx((1.2, 1.6, 0.0), rel=1e-12)
    assert c == pytest.approx((0.6, 0.4, 0.0), rel=1e-12)
    assert refused == pytest.approx(T * (G_F - 0.50272), rel=1e-12)
    # a full S = [[3, 1, 0], [1, 3, 0], [0, 0, 3]]:
    # S^-1 = [[3, -1, 0], [-1, 3, 0], [0, 0, 8/3]] / 8,
    # c = S^-1 (1.8, 2.4, 0) = (3.0, 5.4, 0) / 8 (check: S c = (1.8, 2.4, 0))
    S_full = (3.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 3.0)
    S_inv = (3 / 8, -1 / 8, 0.0, -1 / 8, 3 / 8, 0.0, 0.0, 0.0, 1 / 3)
    _, c, _ = slave_correction_nd(F, V_NEXT, T, MARGIN, S_full, S_inv, F_BEFORE, REACH, SIGMA)
    assert c == pytest.approx((0.375, 0.675, 0.0), rel=1e-12)
    # nothing cut, or no reference to correct: F, no correction, nothing refused
    assert slave_correction_nd(F, V_NEXT, T, 1.0, S, S_inv, F_BEFORE, REACH, SIGMA) == (
        F, ZERO, 0.0)
    assert slave_correction_nd(F, V_NEXT, T, 0.0, ZERO * 3, S_inv, F_BEFORE, REACH, SIGMA) == (
        F, ZERO, 0.0)


def test_hand_computed_tank_force_on_two_axes():
    # F - d v = (3, 4) - 10 (0.06, 0.08) = (2.4, 3.2), |.| = 4 N; no sigma: the bound on 2 u is
    # 6.8e-4 * 4 + 0.2 * 2 = 0.40272 W; the damper's part -d v = (-0.6, -0.8) scaled by 2 / 4
    held, F_tlc = tank_force_nd(F, 10.0, (0.06, 0.08, 0.0), V_NEXT, T, 0.40272 * T + 0.1, 0.1,
                                F_BEFORE, REACH)
    assert held == pytest.approx((1.2, 1.6, 0.0), rel=1e-12)
    assert F_tlc == pytest.approx((-0.3, -0.4, 0.0), rel=1e-12)


def test_hand_computed_master_damper_per_axis():
    # eq. (16): d = -alpha H = 2 * 0.5 = 1 Ns/m, plus ahead (0.5, 3, 0), at most d_max = 2:
    # d = (1.5, 2, 1); with a large margin nothing is cut: F - d v
    v = (0.2, 0.1, -0.4)
    out = master_force_nd(F, v, V_NEXT, T, 1e3, -0.5, 2.0, 2.0, F_BEFORE, REACH, SIGMA,
                          (0.5, 3.0, 0.0))
    assert out == pytest.approx((3.0 - 0.3, 4.0 - 0.2, 0.4), rel=1e-15)


def test_drift_and_closing_energy_add_the_axes():
    # per axis 0.5 (B K_d + M K_d^2) (dF / k)^2: x: 0.5 (70 * 2 + 1 * 4) (40 / 4000)^2 = 7.2e-3,
    # y: 0.5 (10 * 2 + 2 * 4) (-20 / 2000)^2 = 1.4e-3, z: no spring
    assert closing_energy_nd((40.0, -20.0, 5.0), (4000.0, 2000.0, 0.0), (70.0, 10.0, 1.0),
                             (1.0, 2.0, 1.0), 2.0) == pytest.approx(8.6e-3, rel=1e-12)
    # per axis (F_n^2 - F_r^2) / (2 k), at least 0: x (100 - 36) / 8000 = 8e-3, y 0
    assert drift_energy_nd((10.0, 1.0, 0.0), (6.0, 3.0, 0.0),
                           (4000.0, 2000.0, 0.0)) == pytest.approx(8e-3, rel=1e-12)


def test_prediction_error_on_the_norm_of_the_miss():
    # miss (0.3, 0.4, 0): twice its norm 0.5; or the old sigma forgetting T / 0.1 of itself
    assert prediction_error_nd((0.3, 0.4, 1.0), (0.0, 0.0, 1.0), 0.2, T) == pytest.approx(1.0)
    assert prediction_error_nd(ZERO, ZERO, 2.0, T) == 2.0 * (1.0 - T / 0.1)


# ---- along one axis: the 1-DOF functions bit for bit ------------------------------------------

def signed(hi, lo=1e-100):
    """0, or a magnitude in [lo, hi] of either sign (squares stay normal floats: vec's norm)."""
    return st.just(0.0) | st.floats(lo, hi) | st.floats(-hi, -lo)


axis = st.sampled_from((0, 1, 2))
force, speed = signed(1e4), signed(10.0)
margin = signed(10.0)
sigma = st.just(0.0) | st.floats(1e-9, 1.0)
mass = st.floats(0.01, 100.0)
damping = st.just(0.0) | st.floats(1e-6, 50.0)  # Ns/m
period = st.floats(1e-4, 0.05)


def along(i, x):
    return tuple(x if j == i else 0.0 for j in range(3))


def reach_for(i, dt, M, other):
    """The diagonal reach with mass M on axis i, another mass on the others (it must not
    matter)."""
    return diagonal_reach(dt, tuple(M if j == i else other for j in range(3)))


@given(axis, force, speed, period, margin, force, mass, mass, sigma)
def test_fit_vec_is_fit_output_along_one_axis(i, f, vn, dt, W, fb, M, other, s):
    expected = fit_output(f, vn, dt, W, fb, 0.5 * dt / M, s)
    assert fit_vec(along(i, f), along(i, vn), dt, W, along(i, fb),
                   reach_for(i, dt, M, other), s) == along(i, expected)


@given(axis, force, speed, speed, period, margin, signed(1.0), damping, damping, force, mass,
       sigma)
def test_master_force_nd_is_master_force_along_one_axis(i, f, v, vn, dt, W, harvest, d_max,
                                                        ahead, fb, M, s):
    expected = master_force(f, v, vn, dt, W, harvest, 2.0, d_max, fb, 0.5 * dt / M, s, ahead)
    # the other axes' ahead damps nothing: their velocity is 0
    got = master_force_nd(along(i, f), along(i, v), along(i, vn), dt, W, harvest, 2.0, d_max,
                          along(i, fb), reach_for(i, dt, M, 1.0), s,
                          tuple(ahead if j == i else 7.0 for j in range(3)))
    assert got == along(i, expected)


@given(axis, force, speed, period, margin, st.just(0.0) | st.floats(0.01, 100.0), force, mass,
       sigma)
def test_slave_correction_nd_is_slave_correction_along_one_axis(i, f, vn, dt, W, sens, fb, M, s):
    target, c, refused = slave_correction(f, vn, dt, W, sens, fb, 0.5 * dt / M, s)
    S = (sens, 0.0, 0.0, 0.0, sens, 0.0, 0.0, 0.0, sens)
    got = slave_correction_nd(along(i, f), along(i, vn), dt, W, S, (math.nan,) * 9,
                              along(i, fb), reach_for(i, dt, M, 3.0), s)
    assert got == (along(i, target), along(i, c), refused)


@given(axis, force, damping, speed, speed, period, margin, force, mass)
def test_tank_force_nd_is_tank_force_along_one_axis(i, f, d, v, vn, dt, H, fb, M):
    held, F_tlc = tank_force(f, d, v, vn, dt, H, 0.01, fb, 0.5 * dt / M)
    got = tank_force_nd(along(i, f), d, along(i, v), along(i, vn), dt, H, 0.01, along(i, fb),
                        reach_for(i, dt, M, 5.0))
    assert got == (along(i, held), along(i, F_tlc))


@given(axis, speed, speed, st.floats(0.0, 1.0), period, force, force, st.floats(1.0, 1e4),
       st.floats(0.0, 100.0), mass, st.floats(0.0, 20.0))
def test_the_scalars_are_the_1dof_ones_along_one_axis(i, v, vp, s, dt, Fn, Fr, k, B, M, K_d):
    assert prediction_error_nd(along(i, v), along(i, vp), s, dt) == prediction_error(v, vp, s,
                                                                                       dt)
    ks = along(i, k)
    assert closing_energy_nd(along(i, Fn), ks, along(i, B), tuple(M for _ in range(3)),
                             K_d) == closing_energy(Fn, k, B, M, K_d)
    assert drift_energy_nd(along(i, Fn), along(i, Fr), ks) == drift_energy(Fn, Fr, k)
