"""Bounded Operator: the slave-side one-port with the paper's human, against a brute force."""

import dataclasses

import numpy as np
import pytest

import telepass
from telepass.analysis.design import design_report
from telepass.analysis.operator import (
    bounded_operator,
    human_impedance,
    min_operator_damping,
    operator_report,
    operator_sentence,
    output_admittance,
)
from telepass.analysis.search import chain_with_mu_lambda
from telepass.analysis.twoport import Chain, hybrid

PAPER = telepass.load_scenario("paper")
M_M, B_M, M_S, B_S, KP, KV, MU, LAM = 0.64, 3.4, 0.61, 11.0, 4000.0, 80.0, 0.75, 0.5
K_H = 20.0


def re_y_by_hand(w, b_h, k_h=K_H):
    """P-F, continuous, written out: F_h = -Z_h v_m, F_m = lam F_e, so
    (M_m s + B_m + Z_h) v_m = lam F_e and (M_s s + B_s + Kv + Kp/s) v_s = F_e + mu Kp v_m / s:
    Y_out = (1 + lam mu Kp / (s (Z_m + Z_h))) / Z_cs."""
    s = 1j * w
    Z_m = M_M * s + B_M + b_h + k_h / s
    Z_cs = M_S * s + B_S + KV + KP / s
    return ((1 + LAM * MU * KP / (s * Z_m)) / Z_cs).real


W_BRUTE = np.logspace(-2, 4, 200_001)


def brute_min_damping():
    """Bisection on b_h of the dense-grid minimum of the hand formula."""
    lo, hi = 0.0, 100.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if re_y_by_hand(W_BRUTE, mid).min() >= -1e-12 else (mid, hi)
    return hi


def test_output_admittance_equals_the_hand_formula():
    chain = Chain.from_scenario(PAPER)
    w = np.logspace(-1, 3, 7)
    y = output_admittance(hybrid(chain, w), human_impedance(w, 0.0, 4.0, K_H))
    np.testing.assert_allclose(y.real, re_y_by_hand(w, 4.0), rtol=1e-10, atol=1e-15)


def test_paper_human_is_too_light_for_the_slave_port():
    chain = Chain.from_scenario(PAPER)
    v = bounded_operator(chain, 4.0, K_H)
    assert v.holds is False
    assert v.margin == pytest.approx(re_y_by_hand(W_BRUTE, 4.0).min(), rel=1e-4)
    # the internal resonance of master + human against the slave loop, near 5 Hz
    assert 4.0 < v.worst_omega / (2 * np.pi) < 6.5
    need = min_operator_damping(chain, K_H)
    assert need == pytest.approx(brute_min_damping(), rel=1e-3)
    assert 4.0 < need < 8.0
    assert bounded_operator(chain, 1.01 * need, K_H).holds is True
    assert bounded_operator(chain, 0.99 * need, K_H).holds is False


def test_sampled_slave_port_is_never_passive():
    # Re h22 < 0 near Nyquist (the sampled slave loop is active, Colgate): as b_h -> inf,
    # Y_out -> h22, so no operator damping helps
    chain = Chain.from_scenario(PAPER, "sampled")
    assert min_operator_damping(chain, K_H) is None
    assert bounded_operator(chain, 1e4, K_H).holds is False


def test_without_force_feedback_the_slave_port_is_passive_for_any_grasp():
    chain = Chain.from_scenario(PAPER)
    G = chain.G.copy()
    G[0, 5] = 0.0  # lam = 0: nothing reaches the master, Y_out = h22 = 1 / Z_cs
    assert min_operator_damping(dataclasses.replace(chain, G=G), K_H) == 0.0


def test_design_reports_it_and_reproduce_says_it():
    r = design_report(PAPER)["bounded_operator"]
    assert r["passive"] is False and r["human_damping"] == 4.0 and r["human_stiffness"] == K_H
    assert r["min_operator_damping"] == pytest.approx(brute_min_damping(), rel=1e-3)
    text = operator_sentence(r)
    assert "not passive" in text and f"{r['min_operator_damping']:.3g} Ns/m" in text
    assert "Fig. 6" in text
    firm = telepass.load_scenario(PAPER, {"human.damping": 8.0})
    assert "passive (it needs" in operator_sentence(operator_report(firm, "continuous"))


def test_the_largest_mu_lambda_for_the_operator_is_where_the_slave_port_stops_being_passive():
    # the paper's operator (20 N/m, 4 Ns/m) is not enough at mu*lam = 0.375: the bound is
    # below it, and a direct check of the criterion brackets it within 1e-6 relative
    bound = design_report(PAPER)["bounded_operator"]["mu_lambda_max"]
    assert 0.0 < bound < 0.375
    for x, passes in ((bound * (1 - 1e-6), True), (bound * (1 + 1e-6), False)):
        chain = chain_with_mu_lambda(PAPER, x)
        assert bounded_operator(chain, 4.0, K_H).holds is passes
