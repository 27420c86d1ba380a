"""The per-port observer and passivity controllers (telepass.ports), with hand-computed values."""

import pytest

import telepass
from telepass.ports import VELOCITY_GUARD, master_damping, observe, slave_correction, split
from telepass.tdpc import ALWAYS, NEVER, WHEN_NEGATIVE, resolve


def test_split_books_input_and_output_apart():
    assert split(1.0, 2.0, 0.25) == (1.25, 2.0)  # the device put 0.25 J in
    assert split(1.0, 2.0, -0.25) == (1.0, 2.25)  # the controller put 0.25 J out
    assert split(1.0, 2.0, 0.0) == (1.0, 2.0)


def test_the_margin_is_what_was_received_plus_credits_minus_the_output():
    # received 1.0 J, credited 0.1 J, out 0.4 J before and 0.3 J now: 1.0 + 0.1 - 0.7 = 0.4
    credit, margin, unpaid = observe(1.0, 0.1, 0.4, 0.3, 0.05, NEVER, 0.0)
    assert (credit, unpaid) == (0.1, 0.0)
    assert margin == pytest.approx(0.4, abs=1e-15)


def test_output_beyond_the_margin_is_unpaid_and_a_deficit_makes_all_of_it_unpaid():
    # 0.7 J available before the period, 0.9 J out: 0.2 J not covered
    _, margin, unpaid = observe(1.0, 0.1, 0.4, 0.9, 0.0, NEVER, 0.5)
    assert margin == pytest.approx(-0.2, abs=1e-15)
    assert unpaid == pytest.approx(0.5 + 0.2, abs=1e-15)
    # already in deficit (-0.2 J): the whole 0.1 J output is unpaid
    _, margin, unpaid = observe(1.0, 0.1, 1.3, 0.1, 0.0, NEVER, 0.7)
    assert margin == pytest.approx(-0.3, abs=1e-15)
    assert unpaid == pytest.approx(0.8, abs=1e-15)


def test_friction_is_credited_always_or_only_when_the_margin_would_go_negative():
    assert observe(1.0, 0.0, 0.0, 0.3, 0.05, ALWAYS, 0.0)[0] == 0.05
    assert observe(1.0, 0.0, 0.0, 0.3, 0.05, WHEN_NEGATIVE, 0.0)[0] == 0.0  # 0.7 J left
    credit, margin, _ = observe(1.0, 0.0, 0.0, 1.02, 0.05, WHEN_NEGATIVE, 0.0)
    assert credit == 0.05 and margin == pytest.approx(0.03, abs=1e-15)  # -0.02 + 0.05


def test_the_master_damper_keeps_the_predicted_output_within_the_margin():
    # F = 2 N at v = 0.1 m/s over T = 1 ms would put out 2e-4 J; with a margin of 5e-5 J the
    # damper takes 1.5e-4 J = d v^2 T: d = 1.5e-4 / (0.01 * 1e-3) = 15 Ns/m
    assert master_damping(2.0, 0.1, 1e-3, 5e-5, 0.0, 1000.0, 1e9) == pytest.approx(15.0)
    # a negative margin counts as none: all 2e-4 J, d = 20 Ns/m, so F - d v = 0
    assert master_damping(2.0, 0.1, 1e-3, -1.0, 0.0, 1000.0, 1e9) == pytest.approx(20.0)
    assert master_damping(2.0, 0.1, 1e-3, -1.0, 0.0, 1000.0, 8.0) == 8.0  # the cap
    # a force against the motion puts nothing out: only the harvest, eq. (16): 1000 * 2e-3
    assert master_damping(-2.0, 0.1, 1e-3, 0.0, -2e-3, 1000.0, 1e9) == pytest.approx(2.0)
    # below the guard the controller does not act
    assert master_damping(2.0, 0.5 * VELOCITY_GUARD, 1e-3, 0.0, 0.0, 1000.0, 1e9) == 0.0


def test_the_slave_controller_changes_its_reference_so_the_output_fits_the_margin():
    # F = 3 N at v = 0.2 m/s, T = 1 ms: 6e-4 J predicted, margin 2e-4 J: the force becomes
    # 2e-4 / (0.2 * 1e-3) = 1 N, by a reference velocity change of (3 - 1) / 4 = 0.5 m/s
    F, c = slave_correction(3.0, 0.2, 1e-3, 2e-4, 4.0)
    assert F == pytest.approx(1.0) and c == pytest.approx(0.5)
    assert slave_correction(3.0, 0.2, 1e-3, 1e-3, 4.0) == (3.0, 0.0)  # it fits: unchanged
    assert slave_correction(3.0, -0.2, 1e-3, 0.0, 4.0) == (3.0, 0.0)  # against the motion
    assert slave_correction(3.0, 0.2, 1e-3, 0.0, 0.0) == (3.0, 0.0)  # no reference to change


def test_the_per_port_presets_refuse_a_kinetic_credit_and_name_their_drift_gain():
    sc = telepass.load_scenario("paper", ["tdpc.device_dynamics=true"])
    with pytest.raises(telepass.ScenarioError, match="device_dynamics.*no passive form"):
        resolve(sc.tdpc, "delayed")
    sc = telepass.load_scenario("paper", ["tdpc.drift_gain=5"])
    assert resolve(sc.tdpc, "delayed").label == "delayed+drift_gain=5"
    assert resolve(sc.tdpc, "standard").label == "standard"  # no reference to correct


def test_a_controller_whose_slave_does_not_follow_the_master_has_no_split():
    sc = telepass.load_scenario("paper", ["controller.kp=0"])  # F_s = -kv v_s only
    with pytest.raises(telepass.ScenarioError, match="controller.type.*no site split"):
        telepass.simulate(sc, "delayed")
