"""The vector cut (telepass.sim.nd.vector_ports.fit_vec) as geometry: it scales F towards 0 along
F, its predicted output bound fits the margin, and it commutes with rotations (hypothesis)."""

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from telepass.sim.nd.vector_ports import fit_vec, slave_correction_nd
from telepass.sim.ports import CUT_REACH

component = st.floats(-100.0, 100.0)
vector = st.tuples(component, component, component)
speed = st.floats(-2.0, 2.0)
velocity = st.tuples(speed, speed, speed)
unit = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
                 st.floats(-1.0, 1.0))
T = 1e-3


def rotation(q):
    """The rotation matrix of the (normalised) quaternion q."""
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def bound(F, v_next, F_before, R, sigma):
    """g(F') = F' . (v_next - R F_before) + CUT_REACH F'^T R F' + sigma |F'|, in numpy."""
    F = np.asarray(F)
    return (F @ (np.asarray(v_next) - R @ np.asarray(F_before)) + CUT_REACH * F @ R @ F
            + sigma * np.linalg.norm(F))


def inertia_reach(q, masses):
    """R = 0.5 T M^-1 of a full inertia M = Q diag(masses) Q^T."""
    Q = rotation(q)
    return 0.5 * T * Q @ np.diag(1.0 / np.asarray(masses)) @ Q.T


masses = st.tuples(st.floats(0.05, 5.0), st.floats(0.05, 5.0), st.floats(0.05, 5.0))


@given(vector, velocity, vector, st.floats(-0.01, 0.05), st.floats(0.0, 0.5), unit, masses)
def test_the_cut_force_is_along_F_no_larger_and_fits_the_margin(F, v_next, F_before, margin,
                                                                sigma, q, M):
    assume(np.linalg.norm(q) > 0.1)
    R = inertia_reach(q, M)
    cut = np.array(fit_vec(F, v_next, T, margin, F_before, tuple(R.ravel()), sigma))
    F = np.asarray(F)
    size = np.linalg.norm(F)
    assert np.linalg.norm(cut) <= size * (1 + 1e-15)
    # parallel and the same way: cut = t F / |F|, 0 <= t
    assert np.linalg.norm(np.cross(cut, F)) <= 1e-12 * size * size
    assert cut @ F >= 0.0
    # the predicted output bound within the margin (rounding: relative to the terms' size)
    scale = abs(bound(F, v_next, F_before, R, sigma)) + size * 10.0 + 1.0
    assert bound(cut, v_next, F_before, R, sigma) <= max(margin, 0.0) / T + 1e-12 * scale
    if not (cut == F).all():  # cut: it takes the whole margin (the largest t that fits)
        assert abs(bound(cut, v_next, F_before, R, sigma) - max(margin, 0.0) / T) <= (
            1e-9 * scale)


@given(vector, velocity, vector, st.floats(-0.01, 0.05), st.floats(0.0, 0.5), unit,
       st.floats(0.05, 5.0))
def test_the_cut_commutes_with_rotations_for_an_isotropic_device(F, v_next, F_before, margin,
                                                                 sigma, q, M):
    assume(np.linalg.norm(q) > 0.1)
    Q = rotation(q)
    r = 0.5 * T / M
    R = (r, 0.0, 0.0, 0.0, r, 0.0, 0.0, 0.0, r)

    def turned(u):
        return tuple(Q @ np.asarray(u))

    cut = np.array(fit_vec(F, v_next, T, margin, F_before, R, sigma))
    turned_cut = np.array(fit_vec(turned(F), turned(v_next), T, margin, turned(F_before), R,
                                  sigma))
    assert np.linalg.norm(turned_cut - Q @ cut) <= 1e-12 * (np.linalg.norm(F) + 1e-300)


@given(vector, velocity, vector, st.floats(-0.01, 0.05), st.floats(0.0, 0.5), unit)
def test_the_slave_correction_makes_the_command_the_target(F, v_next, F_before, margin, sigma,
                                                            q):
    # a full sensitivity S = Q diag(3, 5, 7) Q^T Ns/m: the command changes by -S c, so
    # F - S c must be the target; what is refused is g(F) - g(target) >= 0 (times T)
    assume(np.linalg.norm(q) > 0.1)
    Q = rotation(q)
    S = Q @ np.diag([3.0, 5.0, 7.0]) @ Q.T
    r = 0.5 * T / 0.7
    R = (r, 0.0, 0.0, 0.0, r, 0.0, 0.0, 0.0, r)
    target, c, refused = slave_correction_nd(F, v_next, T, margin, tuple(S.ravel()),
                                             tuple(np.linalg.inv(S).ravel()), F_before, R,
                                             sigma)
    assert np.allclose(np.asarray(F) - S @ np.asarray(c), target, rtol=0, atol=1e-10)
    Rm = r * np.eye(3)
    expected = T * (bound(F, v_next, F_before, Rm, sigma) - bound(target, v_next, F_before,
                                                                  Rm, sigma))
    assert refused >= 0.0 and abs(refused - expected) <= 1e-12 * (abs(expected) + 1.0)
