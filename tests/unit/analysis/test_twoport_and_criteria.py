"""Two-port, criteria and design bounds; closed forms of eq. (5)/(6) against the numerics."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import telepass
from telepass.analysis.bep import bep, bep_frequencies, wall_minimum
from telepass.analysis.bounds import absolute_stability_bound, bep_bound, bep_branch
from telepass.analysis.criteria import llewellyn, raisbeck
from telepass.analysis.design import absolute_stability_limit, bep_limit, design_report
from telepass.analysis.twoport import (
    Chain,
    admittance,
    environment_impedance,
    hybrid,
    impedance,
    input_impedance,
    terminated_poles,
    transparency_error,
    z_width,
)

PAPER = telepass.load_scenario("paper")
# Table I
M_M, B_M, M_S, B_S, KP, KV = 0.64, 3.4, 0.61, 11.0, 4000.0, 80.0


def scenario(M_s=M_S, B_m=B_M, B_s=B_S, kp=KP, kv=KV, mu=0.75, lam=0.5, M_m=M_M):
    return telepass.load_scenario(PAPER, {
        "master.mass": M_m, "master.damping": B_m, "slave.mass": M_s, "slave.damping": B_s,
        "controller.kp": kp, "controller.kv": kv, "controller.position_scale": mu,
        "controller.force_scale": lam})


def test_hybrid_matrix_of_position_force_by_hand():
    # At w = 10 rad/s, s = 10j: h11 = M_m s + B_m = 3.4 + 6.4j; h12 = -lam = -0.5;
    # P = M_s s^2 + (B_s + Kv) s + Kp = -61 + 910j + 4000 = 3939 + 910j;
    # h21 = Kp mu / P = 3000 / P; h22 = s / P.
    h = hybrid(Chain.from_scenario(PAPER), np.array([10.0]))[0]
    P = 3939 + 910j
    np.testing.assert_allclose(h, [[3.4 + 6.4j, -0.5], [3000 / P, 10j / P]], rtol=1e-12)


def test_impedance_and_admittance_forms_are_consistent():
    h = hybrid(Chain.from_scenario(PAPER), np.logspace(-1, 3, 5))
    z, y = impedance(h), admittance(h)
    np.testing.assert_allclose(np.linalg.inv(z), y, rtol=1e-9)
    # Z_in with the slave clamped (v_s = 0) is z11; with Z_e -> infinity Z_in -> z11 too
    np.testing.assert_allclose(input_impedance(h, 1e12), z[:, 0, 0], rtol=1e-6)


def test_poles_on_a_wall_are_the_slave_loop_roots():
    # P-F on a spring K_e: the slave loop M_s s^2 + (B_s + Kv) s + (Kp + K_e) is among the poles
    poles = terminated_poles(Chain.from_scenario(PAPER), K_e=2000.0)
    for root in np.roots([M_S, B_S + KV, KP + 2000.0]):
        assert np.min(np.abs(poles - root)) < 1e-6 * abs(root)
    assert np.all(poles.real <= 1e-9)


def test_transparency_error_and_z_width():
    chain = Chain.from_scenario(PAPER)
    w = np.logspace(-1, 0, 5)
    # well below the slave loop's bandwidth the human feels lam mu times the slave PD (Kp) in
    # series with the wall: Z_t ~ lam mu (Kp K_e / (Kp + K_e)) / s, so the relative error
    # against lam mu K_e / s is K_e / (Kp + K_e) = 450 / 4450 = 0.1011
    err = transparency_error(hybrid(chain, w), environment_impedance(w, 450.0), 0.75, 0.5)
    assert err[0] == pytest.approx(450.0 / 4450.0, rel=1e-2)
    assert z_width(chain, np.logspace(-1, 2, 50), 2000.0) > z_width(
        chain, np.logspace(-1, 2, 50), 450.0) > 0


def test_table_i_closed_forms_by_hand():
    # eq. (5): min(4 * 3.4 / 91, 3.4 * 91 / (0.61 * 4000)) = min(0.14945, 0.12680)
    assert absolute_stability_bound(M_S, B_M, B_S, KP, KV) == pytest.approx(309.4 / 2440)
    # eq. (6), b = 91 > B_lim = sqrt(2 * 4500 * 0.61) = 74.1, Ke <= Kp: branch 2
    # 3.4 * 4500^2 / (91 * 4000 * 500) = 0.378297 (the paper: 0.38)
    assert bep_branch(M_S, B_S, KP, KV, 500.0) == 2
    assert bep_bound(M_S, B_M, B_S, KP, KV, 500.0) == pytest.approx(0.3782967, rel=1e-6)
    # 3.4 * 6000^2 / (91 * 4000 * 2000) = 0.168132 (the paper: 0.17)
    assert bep_bound(M_S, B_M, B_S, KP, KV, 2000.0) == pytest.approx(0.1681319, rel=1e-6)
    # branch 1, Kv = 20: b = 31 <= 74.1: 3.4*31/(0.61*4000) * (1 + 8 - 961/(4*500*0.61))
    assert bep_branch(M_S, B_S, KP, 20.0, 500.0) == 1
    assert bep_bound(M_S, B_M, B_S, KP, 20.0, 500.0) == pytest.approx(
        105.4 / 2440 * (9 - 961 / 1220))
    # branch 3, Kv = 100, Ke = 5000 > Kp: b = 111 > B_lim = 2 sqrt(4000 * 0.61) = 98.8
    assert bep_branch(M_S, B_S, KP, 100.0, 5000.0) == 3
    assert bep_bound(M_S, B_M, B_S, KP, 100.0, 5000.0) == pytest.approx(4 * 3.4 / 111)


def test_paper_numbers_from_the_numeric_criteria():
    report = design_report(PAPER)
    assert report["mu_lambda"] == 0.375
    assert report["two_port_passive"] is False
    assert report["absolute_stability"]["mu_lambda_max"] == pytest.approx(0.1268, abs=5e-5)
    be = report["bounded_environment"]
    assert be["ke_max"] == 2000.0 and be["passive"] is False
    assert be["mu_lambda_max"] == pytest.approx(0.17, abs=0.005)  # Section VI
    assert bep_limit(PAPER, 500.0) == pytest.approx(0.38, abs=0.005)  # Section VI
    # eq. (6) branch 2 solved for K: 3.4 (4000 + K)^2 = 0.375 * 91 * 4000 K -> K = 505.67
    assert be["guaranteed_ke_max"] == pytest.approx(505.67, rel=1e-4)


@pytest.mark.parametrize("ke_max", [-1.0, math.nan, math.inf])
def test_bad_ke_max(ke_max):
    with pytest.raises(telepass.ScenarioError, match="^ke_max: must be a finite stiffness >= 0"):
        design_report(PAPER, ke_max)


positive = st.floats(0.05, 5.0)


@settings(max_examples=60)
@given(M_s=positive, B_m=positive, B_s=st.floats(0.1, 50), kp=st.floats(100, 1e4),
       kv=st.floats(0.0, 200))
def test_absolute_stability_numeric_equals_eq5(M_s, B_m, B_s, kp, kv):
    numeric = absolute_stability_limit(scenario(M_s=M_s, B_m=B_m, B_s=B_s, kp=kp, kv=kv))
    assert numeric == pytest.approx(absolute_stability_bound(M_s, B_m, B_s, kp, kv), rel=1e-4)


@settings(max_examples=40)
@given(branch=st.sampled_from([1, 2, 3]), M_s=positive, B_m=positive,
       kp=st.floats(100, 1e4), ke_ratio=st.floats(0.02, 50), u=st.floats(0.05, 0.95),
       share=st.floats(0.0, 1.0))
def test_bep_numeric_equals_eq6_in_every_branch(branch, M_s, B_m, kp, ke_ratio, u, share):
    # Draw a parameter set inside the requested branch: K_e_max relative to Kp, and the
    # slave damping b = B_s + Kv relative to B_lim.
    ke = kp * (min(ke_ratio, 1.0) if branch == 2 else ke_ratio if branch == 1
               else max(ke_ratio, 1.02))
    b_lim = min(math.sqrt(2 * (kp + ke) * M_s), 2 * math.sqrt(kp * M_s))
    b = b_lim * u if branch == 1 else b_lim / u
    B_s = max(share * b, 1e-3)
    kv = b - B_s
    assert bep_branch(M_s, B_s, kp, kv, ke) == branch
    numeric = bep_limit(scenario(M_s=M_s, B_m=B_m, B_s=B_s, kp=kp, kv=kv), ke)
    assert numeric == pytest.approx(bep_bound(M_s, B_m, B_s, kp, kv, ke), rel=1e-4)


@settings(max_examples=40)
@given(M_s=positive, B_m=positive, B_s=st.floats(0.1, 50), kp=st.floats(100, 1e4),
       kv=st.floats(0.0, 200), mu=st.floats(0.1, 3), lam=st.floats(0.01, 3))
def test_position_force_is_never_two_port_passive(M_s, B_m, B_s, kp, kv, mu, lam):
    # Willaert et al., quoted in Section III-A
    chain = Chain.from_scenario(scenario(M_s=M_s, B_m=B_m, B_s=B_s, kp=kp, kv=kv, mu=mu,
                                         lam=lam))
    assert not raisbeck(chain).holds


def test_a_narrow_resonance_the_plain_grid_misses_is_found():
    # A lightly damped slave (b = B_s + Kv = 0.05 Ns/m): Re Z_in dips only in a band about
    # b / M_s = 0.08 rad/s wide at sqrt((Kp + K_e) / M_s) = 90.5 rad/s. At 1.05 times the eq. (6)
    # bound (branch 1) the chain is not passive, but only inside that band.
    ke = 1000.0
    bound = bep_bound(M_S, B_M, 0.05, KP, 0.0, ke)
    above = Chain.from_scenario(scenario(B_s=0.05, kv=0.0, lam=1.05 * bound / 0.75))
    below = Chain.from_scenario(scenario(B_s=0.05, kv=0.0, lam=0.95 * bound / 0.75))
    w = bep_frequencies(above, ke)
    assert wall_minimum(hybrid(above, w), w, ke)[0].min() > 0  # the log grid alone passes
    assert not bep(above, ke, refine=False).holds  # the poles' resonances bracket the dip
    assert not bep(above, ke).holds
    assert bep(above, ke).margin == pytest.approx(-0.17, rel=1e-6)  # 3.4 * (1 - 1.05)
    assert bep(below, ke).holds
    assert llewellyn(Chain.from_scenario(PAPER)).holds is False
