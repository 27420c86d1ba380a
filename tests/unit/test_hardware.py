"""Sensor and actuator non-idealities, and the plant step on stiff walls."""

import numpy as np
import pytest
from tests.reference_kernel import reference_inputs, run_kernel

import telepass
from telepass.config.presets import resolve
from telepass.sim.setpoints import setpoint_table
from telepass.sim.signals import SIGNALS
from telepass.sim.simulate import plant_substeps

FREE = {"duration": 1.0, "environment.segments.1.start": 0.5,
        "environment.wall_position": -5.0}  # the slave never reaches the wall


def _run(overrides, preset="none"):
    return telepass.simulate(telepass.load_scenario("paper", {**FREE, **overrides}), preset)


def test_encoder_resolution_quantises_what_the_controller_sees():
    # q_m(0) = 0.0123 m read by a 0.01 m encoder is 0.01 m: F_s(0) = Kp mu 0.01 = 30 N
    # (Table I: Kp = 4000 N/m, mu = 0.75), instead of 4000 * 0.75 * 0.0123 = 36.9 N exact.
    exact = _run({"master.initial_position": 0.0123})
    coarse = _run({"master.initial_position": 0.0123, "sensors.position_resolution": 0.01})
    assert exact.F_s[0] == pytest.approx(36.9)
    assert coarse.F_s[0] == pytest.approx(30.0)
    assert exact.q_m[0] == coarse.q_m[0] == 0.0123  # outputs are the true positions


def test_force_bias_reaches_the_master_through_eq2():
    # In free space F_e = 0, so F_m = lam (F_e + bias) = 0.5 * 0.3 = 0.15 N at every sample.
    r = _run({"sensors.force_bias": 0.3})
    np.testing.assert_allclose(r.F_m, 0.15)


def test_force_noise_has_the_given_std_and_follows_the_seed():
    a = _run({"sensors.force_noise": 2.0, "seed": 1})
    b = _run({"sensors.force_noise": 2.0, "seed": 1})
    c = _run({"sensors.force_noise": 2.0, "seed": 2})
    # F_m = lam * noise in free space: std lam * 2 N = 1 N (1001 samples: +-5 % is > 2 sigma)
    assert np.std(a.F_m) == pytest.approx(1.0, rel=0.05)
    assert np.array_equal(a.F_m, b.F_m)
    assert not np.array_equal(a.F_m, c.F_m)


def test_actuator_saturation_limits_the_applied_force():
    r = _run({"actuators.max_force": 5.0, "master.initial_position": 0.1})
    assert np.abs(r.F_s).max() > 100.0  # the command: Kp mu 0.1 = 300 N at first
    dq, dW = np.diff(r.q_s), np.diff(r.W_s)  # work of the held force = F dq over a period
    moving = np.abs(dq) > 1e-7
    applied = dW[moving] / dq[moving]
    assert np.abs(applied).max() == pytest.approx(5.0, rel=1e-6)


def test_a_stiff_wall_needs_the_refined_plant_step():
    # 1e7 N/m on the 0.61 kg slave: omega = 4049 rad/s. One RK4 step per 1 ms period has
    # omega h = 4.05 > 2.83, outside RK4's stability interval: in contact the plant itself
    # blows up until the slave is thrown out of the wall (which the unilateral wall limits).
    sc = telepass.load_scenario("paper", {"duration": 6.0, "environment.segments.1.start": 3.0,
                                          "environment.segments.0.stiffness":
                                          1e7, "environment.segments.1.stiffness": 1e7})
    inputs = list(reference_inputs(sc, resolve(sc.tdpc, "extended")))
    assert inputs[-2] == plant_substeps(sc) == 81

    def run(n_sub):
        args = inputs.copy()
        args[-2] = n_sub
        args[3] = setpoint_table(sc.human.setpoint, sc.sample_rate, sc.n_samples, n_sub)
        out = np.zeros((len(SIGNALS), sc.n_samples + 1))
        return run_kernel(*args, out), out

    n_auto, auto = run(81)
    n_fine, fine = run(162)
    coarse = run(1)[1]
    assert n_auto == n_fine == sc.n_samples + 1
    q_w = sc.environment.wall_position

    def penetration(out):
        return q_w - out[1].min()

    # Halving the refined step changes the penetration (34 um) by under 1 % ...
    assert penetration(auto) == pytest.approx(penetration(fine), rel=0.01)
    assert np.abs(auto[3]).max() == pytest.approx(np.abs(fine[3]).max(), rel=0.01)
    # ... while the coarse step makes it 5x and the slave 6x as fast (measured: 178 um, 1.7 m/s)
    assert penetration(coarse) > 3 * penetration(fine)
    assert np.abs(coarse[3]).max() > 3 * np.abs(fine[3]).max()


def test_a_mode_too_fast_to_integrate_is_refused():
    sc = telepass.load_scenario("paper", {"environment.segments.1.stiffness": 1e12})
    with pytest.raises(telepass.ScenarioError,
                       match=r"environment.segments.1.stiffness: .* RK4 steps per sample period"):
        telepass.simulate(sc)
