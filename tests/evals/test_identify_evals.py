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
