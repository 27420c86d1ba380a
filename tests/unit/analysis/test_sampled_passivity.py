"""Colgate and Schenkel's sampled-data passivity of the local position loops."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import telepass
from telepass.analysis.design import design_report
from telepass.analysis.sampled_passivity import (
    colgate_ratio,
    local_loop,
    required_damping,
    sampled_passivity,
)
from telepass.analysis.twoport import Chain

PAPER = telepass.load_scenario("paper")


def test_spring_and_damper_closed_form_k4000_b80():
    # b > K T / 2 + |B| = 4000 * 0.0005 + 80 = 82 Ns/m, worst at Nyquist (500 Hz at 1 kHz)
    need, theta = required_damping(4000.0, 80.0, 1e-3)
    assert need == pytest.approx(82.0, abs=1e-9)
    assert theta / (2 * math.pi * 1e-3) == pytest.approx(500.0, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(K=st.floats(0.0, 1e5), B=st.floats(-200.0, 200.0), rate=st.floats(100.0, 1e4))
def test_general_form_equals_the_closed_form(K, B, rate):
    T = 1.0 / rate
    need, _ = required_damping(K, B, T)
    assert need == pytest.approx(K * T / 2 + abs(B), abs=1e-9, rel=1e-12)


def test_the_ratio_by_hand():
    # Re{(1 - e^{-j th})^2} = 2 cos th (cos th - 1): the damper's ratio is -B cos th;
    # at th = pi/2 only the spring is left: K T / 2 = 2.0
    np.testing.assert_allclose(colgate_ratio(np.array([math.pi / 2]), 4000.0, 80.0, 1e-3), 2.0,
                               atol=1e-12)
    np.testing.assert_allclose(colgate_ratio(np.array([math.pi / 3]), 0.0, 80.0, 1e-3), -40.0,
                               rtol=1e-12)


def test_paper_slave_violates_it():
    report = sampled_passivity(Chain.from_scenario(PAPER), 1000.0)
    assert [r["port"] for r in report] == ["slave"]  # position-force: no master loop
    slave = report[0]
    assert slave["required_damping"] == pytest.approx(82.0, abs=1e-9)
    assert slave["physical_damping"] == 11.0
    assert slave["margin"] == pytest.approx(-71.0, abs=1e-9)
    assert slave["worst_frequency"] == pytest.approx(500.0, abs=1e-6)
    assert slave["passive"] is False
    assert design_report(PAPER)["sampled_passivity"] == report


def test_position_position_has_a_master_loop():
    sc = telepass.load_scenario(PAPER, {"controller.type": "position-position",
                                        "master.damping": 10.0})
    chain = Chain.from_scenario(sc)
    # F_m = -lam F_s contains lam Kp mu q_m and lam Kv mu v_m: a spring of
    # 0.5 * 4000 * 0.75 = 1500 N/m and a damper of 0.5 * 80 * 0.75 = 30 Ns/m
    assert local_loop(chain, "master") == pytest.approx((1500.0, 30.0))
    master = sampled_passivity(chain, 1000.0)[0]
    assert master["port"] == "master"
    assert master["required_damping"] == pytest.approx(30.75, abs=1e-9)  # K T / 2 + |B|
    assert master["passive"] is False and master["margin"] == pytest.approx(-20.75, abs=1e-9)
    # the reflected form has no master damper: K T / 2 = 0.75 Ns/m against 10
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(
        update={"type": "position-position-reflected"})})
    master = sampled_passivity(Chain.from_scenario(sc), 1000.0)[0]
    assert master["passive"] is True and master["margin"] == pytest.approx(9.25, abs=1e-9)


def test_a_damped_enough_slave_passes():
    sc = telepass.load_scenario(PAPER, {"slave.damping": 83.0})
    slave = sampled_passivity(Chain.from_scenario(sc), 1000.0)[0]
    assert slave["passive"] is True and slave["margin"] == pytest.approx(1.0, abs=1e-9)
