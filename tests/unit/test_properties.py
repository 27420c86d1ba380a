"""Properties over random parameters (hypothesis; deterministic profile in CI)."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import telepass
from telepass.config.presets import ALWAYS, NEVER, WHEN_NEGATIVE
from telepass.sim.tdpc import balance_update, modulated_damping

finite = st.floats(-10, 10, allow_nan=False)


@given(H=finite, alpha=st.floats(0, 1e4), d_max=st.floats(0.0, 1e3))
def test_damping_is_never_negative_nor_above_its_limit(H, alpha, d_max):
    d = modulated_damping(H, alpha, d_max)
    assert 0.0 <= d <= d_max


@given(H=finite, dH_m=finite, dH_s=finite, dK_m=finite, dK_s=finite,
       dR_m=st.floats(0, 10), dR_s=st.floats(0, 10), scale=st.floats(0.05, 20))
def test_compensating_dissipation_never_lowers_the_balance(H, dH_m, dH_s, dK_m, dK_s, dR_m,
                                                           dR_s, scale):
    never = balance_update(H, dH_m, dH_s, dK_m, dK_s, dR_m, dR_s, True, NEVER, NEVER, scale)
    when = balance_update(H, dH_m, dH_s, dK_m, dK_s, dR_m, dR_s, True, WHEN_NEGATIVE,
                          WHEN_NEGATIVE, scale)
    always = balance_update(H, dH_m, dH_s, dK_m, dK_s, dR_m, dR_s, True, ALWAYS, ALWAYS, scale)
    assert never <= when + 1e-12 <= always + 2e-12


SC = telepass.load_scenario("paper", ["duration=3", "environment.segments.0.stiffness=2000",
                                      "environment.segments.1.start=1.5"])


@given(kp=st.floats(100, 1e4), kv=st.floats(1, 100), mass=st.floats(0.1, 2),
       preset=st.sampled_from(["standard", "extended", "extended-conservative", "none"]))
def test_damper_force_opposes_the_estimated_master_velocity(kp, kv, mass, preset):
    sc = telepass.load_scenario(SC, {"controller.kp": kp, "controller.kv": kv,
                                     "slave.mass": mass})
    r = telepass.simulate(sc, preset)
    v_est = np.zeros_like(r.q_m)
    v_est[1:] = np.diff(r.q_m) * sc.sample_rate
    assert np.all(r.F_pas * v_est <= 0.0)
