"""Eval: the sampled model is what the kernel runs (item C.3-4 of the research notes)."""

import telepass
from telepass.analysis.identify import identify


def test_sampled_model_matches_the_kernel_below_50_hz():
    r = identify(telepass.load_scenario("paper"))
    sampled = r.errors["sampled"].max_relative_error
    continuous = r.errors["continuous"].max_relative_error
    assert sampled < 0.02  # within 2 % up to 50 Hz at 1 kHz (measured: 0.44 %)
    assert sampled < continuous / 5  # and much closer than the paper's model (18.7 %)


def test_position_position_too():
    sc = telepass.load_scenario("paper", {"controller.type": "position-position",
                                          "controller.force_scale": 0.1})
    r = identify(sc, frequencies=[1.0, 5.0, 20.0, 45.0])
    assert r.errors["sampled"].max_relative_error < 0.02
    assert r.errors["sampled"].max_relative_error < r.errors["continuous"].max_relative_error


def test_sampled_model_with_the_channel_delays_matches_a_delayed_kernel():
    # 5 ms forward, 15 ms backward (asymmetric, so swapping the directions would show): the
    # sampled model with z^-5 on the slave's use of the master's packet and z^-15 on the
    # master's use of the slave's matches the two-site kernel as well as without delay
    # (measured: 0.44 %), the same model without the delay term is off by 196 %, swapped 200 %.
    import dataclasses

    from telepass.analysis.frequency_response import TwoPort
    from telepass.analysis.twoport import Chain

    sc = telepass.load_scenario("paper", {"channel.forward.delay": 0.005,
                                          "channel.backward.delay": 0.015})
    r = identify(sc)
    assert r.channel["forward"]["modelled_samples"] == 5
    assert r.channel["backward"]["modelled_samples"] == 15
    sampled = r.errors["sampled"].max_relative_error
    assert sampled < 0.02
    below = r.frequencies <= r.compare_up_to_hz
    chain = Chain.from_scenario(sc, "sampled")
    for other in (dataclasses.replace(chain, tau_f=0.0, tau_b=0.0),
                  dataclasses.replace(chain, tau_f=chain.tau_b, tau_b=chain.tau_f)):
        err = r.measured.relative_error(TwoPort.of(other, r.frequencies))[below].max()
        assert sampled < err / 10


def test_delayed_sampled_poles_give_the_kernel_decay_and_growth_rates():
    # A grasp (k_h = 20 N/m, b_h = 20 Ns/m) holding the slave on a 2000 N/m wall, TDPC off:
    # started at the equilibrium, the oscillation the channel's first packets kick off decays or
    # grows at the rightmost pole's rate. The exact delayed discrete poles (measured when
    # written, per delay: pole / kernel fit of the peaks of q_s): 10 ms -3.9328 / -3.9326 1/s,
    # 16 ms -1.4831 / -1.4831, 22 ms +0.1173 / +0.1173 (unstable, still in contact at 3 s).
    # Without the delay the same model says -10.9 1/s.
    import numpy as np

    from telepass.analysis.sampled_poles import closed_loop_poles
    from telepass.analysis.twoport import Chain
    from telepass.sim.simulate import simulate

    base = {"human.stiffness": 20.0, "human.damping": 20.0, "tdpc.preset": "none",
            "human.setpoint": {"type": "constant", "position": -0.5},
            "environment.wall_position": 0.0, "environment.damping": 0.0,
            "environment.segments": [{"start": 0.0, "stiffness": 2000.0}]}
    rest = simulate(telepass.load_scenario("paper", {**base, "duration": 6.0}))
    q_m, q_s = rest.q_m[-1], rest.q_s[-1]
    undelayed = closed_loop_poles(Chain.from_scenario(rest.scenario, "sampled"), 2000.0, 0.0,
                                  (0.0, 20.0, 20.0)).real.max()
    assert undelayed < -10
    for delay in (0.010, 0.016, 0.022):
        sc = telepass.load_scenario("paper", {**base, "duration": 3.0, "channel.delay": delay,
                                              "master.initial_position": q_m,
                                              "slave.initial_position": q_s})
        rate = closed_loop_poles(Chain.from_scenario(sc, "sampled"), 2000.0, 0.0,
                                 (0.0, 20.0, 20.0)).real.max()
        run = simulate(sc)
        assert np.all(run.q_s < 0)  # in contact throughout: the linear loop
        t = np.arange(len(run.q_s)) / sc.sample_rate
        a = np.abs(run.q_s - q_s)[t > 0.3]
        peaks = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1
        fitted = np.polyfit(t[t > 0.3][peaks], np.log(a[peaks]), 1)[0]
        assert abs(fitted - rate) < 2e-3, (delay, rate, fitted)
