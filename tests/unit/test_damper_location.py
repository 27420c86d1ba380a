"""Where the modulated damper acts (master | both) and how hard (the sampled-data limit)."""

import numpy as np
import pytest

import telepass
from telepass.config.presets import default_max_damping, sampled_damping_limit

PRESETS = ["standard", "extended", "extended-conservative"]


def _roots(a):
    # A free mass under a held damper d from a backward difference, a = d T / M
    # (`telepass.config.presets.sampled_damping_limit`):
    # z^2 - (1 - a/2) z + a/2 = 0.
    return np.roots([1.0, -(1.0 - a / 2.0), a / 2.0])


def test_sampled_damping_limit_is_where_the_held_damper_goes_unstable():
    # 2 M / T: 0.64 kg at 1 kHz -> 1280 Ns/m; the default is half of it, 640 Ns/m.
    assert sampled_damping_limit(0.64, 1000.0) == 1280.0
    assert default_max_damping(0.64, 1000.0) == 640.0
    assert np.all(np.abs(_roots(1.99)) < 1.0)
    assert np.any(np.abs(_roots(2.01)) > 1.0)
    assert np.abs(_roots(1.0)) == pytest.approx([np.sqrt(0.5)] * 2)  # the default's poles


def test_the_default_limit_keeps_a_huge_damper_gain_stable():
    # alpha = 1e6 makes d = alpha |H| far larger than 2 M / T as soon as H < 0.
    for max_damping, diverges in (("none", True), (1.05 * 1280.0, True), (None, False)):
        overrides = {"tdpc.alpha": 1e6}
        if max_damping is not None:
            overrides["tdpc.max_damping"] = max_damping
        r = telepass.simulate(telepass.load_scenario("paper", overrides), "standard")
        assert r.diverged == diverges, max_damping


def test_the_paper_scenario_never_reaches_the_default_limit():
    # So the default changes none of the paper's results: d stays below ~30 Ns/m (alpha |H|).
    for preset in PRESETS:
        r = telepass.simulate("paper", preset)
        assert 1000.0 * max(0.0, -r.H.min()) < 0.1 * default_max_damping(0.64, 1000.0)


# A lightly damped, stiff slave loop against a stiff wall: the sampled PD (kp = 1e4 N/m,
# kv = 1 Ns/m on 0.6 kg with 0.5 Ns/m friction) is active on its own, which a damper at the
# master cannot stop.
SLAVE_LOOP = {"duration": 8.0, "slave.damping": 0.5, "slave.mass": 0.6, "controller.kp": 1e4,
              "controller.kv": 1.0, "environment.segments.0.stiffness": 1e4,
              "environment.segments.1.stiffness": 1e4}


@pytest.mark.parametrize("preset", PRESETS)
def test_a_slave_loop_instability_needs_a_damper_at_the_slave(preset):
    master = telepass.simulate(telepass.load_scenario("paper", SLAVE_LOOP), preset)
    both = telepass.simulate(telepass.load_scenario(
        "paper", {**SLAVE_LOOP, "tdpc.damper_location": "both"}), preset)
    assert master.diverged
    assert not both.diverged
    assert np.abs(both.F_pas_s).max() > 0.0
    assert np.all(master.F_pas_s == 0.0)


def test_extended_credits_the_kinetic_energy_a_self_oscillating_slave_loop_gains():
    # eq. (10) with device dynamics credits the change of the slave's kinetic co-energy, and
    # with slave_dissipation = "always" its friction too. Energy that an active slave loop
    # generates for exactly those is not counted as generated: H hovers near 0 and the dampers
    # act only in part while the devices' kinetic energy grows past everything the human and
    # the wall ever put in, until the run diverges. With "when-negative" friction
    # (extended-conservative) the balance keeps falling and the dampers stop it.
    sc = telepass.load_scenario("paper", {**SLAVE_LOOP, "slave.mass": 0.1,
                                          "tdpc.damper_location": "both"})
    r = telepass.simulate(sc, "extended")
    assert r.diverged
    kinetic = 0.5 * sc.slave.mass * r.v_s**2 + 0.5 * sc.master.mass * r.v_m**2
    port_energy = r.W_h[-1] + r.W_e[-1]  # what the human and the wall put in, in all
    assert kinetic.max() > port_energy + 2.0
    assert r.H.min() > -0.5
    assert not telepass.simulate(sc, "extended-conservative").diverged
