"""Eval: the sampled model is what the kernel runs (item C.3-4 of the research notes)."""

import telepass
from telepass.analysis.identify import identify


def test_sampled_model_matches_the_kernel_below_50_hz():
    r = identify(telepass.load_scenario("paper"))
    sampled = r["models"]["sampled"]["max_relative_error"]
    continuous = r["models"]["continuous"]["max_relative_error"]
    assert sampled < 0.02  # within 2 % up to 50 Hz at 1 kHz (measured: 0.44 %)
    assert sampled < continuous / 5  # and much closer than the paper's model (18.7 %)


def test_position_position_too():
    sc = telepass.load_scenario("paper", {"controller.type": "position-position",
                                          "controller.force_scale": 0.1})
    r = identify(sc, frequencies=[1.0, 5.0, 20.0, 45.0])
    assert r["models"]["sampled"]["max_relative_error"] < 0.02
    assert (r["models"]["sampled"]["max_relative_error"]
            < r["models"]["continuous"]["max_relative_error"])


def test_sampled_model_with_the_channel_delays_matches_a_delayed_kernel():
    # 5 ms forward, 15 ms backward (asymmetric, so swapping the directions would show): the
    # sampled model with z^-5 on the slave's use of the master's packet and z^-15 on the
    # master's use of the slave's matches the two-site kernel as well as without delay
    # (measured: 0.44 %), the same model without the delay term is off by 196 %, swapped 200 %.
    import dataclasses

    import numpy as np

    from telepass.analysis.identify import measured_array, relative_errors
    from telepass.analysis.twoport import Chain, hybrid

    sc = telepass.load_scenario("paper", {"channel.forward.delay": 0.005,
                                          "channel.backward.delay": 0.015})
    r = identify(sc)
    assert r["channel"]["forward"]["modelled_samples"] == 5
    assert r["channel"]["backward"]["modelled_samples"] == 15
    sampled = r["models"]["sampled"]["max_relative_error"]
    assert sampled < 0.02
    f = np.array(r["frequencies"])
    below = f <= r["compare_up_to_hz"]
    h = measured_array(r)
    chain = Chain.from_scenario(sc, "sampled")
    for other in (dataclasses.replace(chain, tau_f=0.0, tau_b=0.0),
                  dataclasses.replace(chain, tau_f=chain.tau_b, tau_b=chain.tau_f)):
        err = relative_errors(h, hybrid(other, 2 * np.pi * f))[below].max()
        assert sampled < err / 10
