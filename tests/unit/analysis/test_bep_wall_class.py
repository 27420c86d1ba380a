"""BEP over the whole spring-damper class: the exact minimum over the rectangle of walls
(K_e in [0, K_e_max], B_e in its range) at each frequency, against brute force, and a chain
that passes at both bounds of B_e but not in between."""

import numpy as np
import pytest

import telepass
from telepass.analysis.criteria import _real_roots, _segment_minimum, bep, wall_class_minimum
from telepass.analysis.design import design_report
from telepass.analysis.search import chain_with_mu_lambda
from telepass.analysis.twoport import Chain, environment_impedance, hybrid, input_impedance

PAPER = telepass.load_scenario("paper")


@pytest.mark.parametrize("model", ["continuous", "sampled"])
@pytest.mark.parametrize("ke_max, be_range", [(2000.0, (0.0, 0.0)), (2000.0, (0.0, 200.0)),
                                              (1e6, (5.0, 500.0))])
def test_class_minimum_is_never_above_a_brute_force_grid_and_meets_it(model, ke_max, be_range):
    chain = Chain.from_scenario(PAPER, model)
    w = np.geomspace(1.0, 3000.0, 60)
    h = hybrid(chain, w)
    exact, k_at, b_at = wall_class_minimum(h, w, ke_max, be_range)
    K = np.concatenate([[0.0], np.geomspace(ke_max * 1e-9, ke_max, 1500)])
    B = np.linspace(be_range[0], be_range[1], 41)
    Z = environment_impedance(w[:, None, None], K[None, :, None], B[None, None, :])
    brute = input_impedance(h[:, None, None], Z).real.reshape(len(w), -1).min(axis=1)
    assert np.all(exact <= brute + 1e-12 * np.abs(brute))  # a minimum, over the whole class
    np.testing.assert_allclose(exact, brute, rtol=1e-2, atol=1e-6)  # and the grid's limit
    # the reported wall is in the class and gives the reported value
    assert np.all((k_at >= 0) & (k_at <= ke_max) & (b_at >= min(be_range))
                  & (b_at <= max(be_range)))
    at = input_impedance(h, environment_impedance(w, k_at, b_at)).real
    np.testing.assert_allclose(at, exact, rtol=1e-9, atol=1e-12)


def test_segment_minimum_by_hand():
    # A one-port h11 = 1, h12 h21 = -1, h22 = 0: Z_in = 1 + Z_e. On Z_e = -3 + t (2 + 2j),
    # Re Z_in = -2 + 2t: minimum -2 at t = 0. With h22 = 1: Z_in = 1 + Z_e / (1 + Z_e);
    # on Z_e = t * 2 (a damper 0..2), Re Z_in = 1 + t 2 / (1 + 2t) is increasing: 1 at t = 0.
    h = np.array([[[1.0, 1.0], [-1.0, 0.0]]], dtype=complex)
    assert _segment_minimum(h, -3.0 + 0j, 2 + 2j) == (pytest.approx(-2.0), pytest.approx(0.0))
    h[0, 1, 1] = 1.0
    assert _segment_minimum(h, 0j, 2.0 + 0j) == (pytest.approx(1.0), pytest.approx(0.0))
    # roots of 2 t^2 - 3 t + 1 = (2t - 1)(t - 1): 1 and 0.5 (either order)
    assert sorted(float(r) for r in _real_roots(2.0, -3.0, 1.0)) == [0.5, 1.0]


def test_a_damper_between_the_bounds_is_the_worst_wall():
    # A lightly damped P-F slave (B_s = 12, Kv = 1 Ns/m), mu lam = 0.3, springs up to 160 N/m
    # and dampers 0 .. 90 Ns/m: with B_e at either bound Z_in is positive real (the check
    # before this module), but B_e = 30 Ns/m on the 160 N/m spring gives Re Z_in(110j) =
    # -0.393 Ns/m (evaluated directly below): the class is not passive, and BEP must say so.
    sc = telepass.load_scenario("paper", {"slave.damping": 12.0, "controller.kv": 1.0})
    chain = chain_with_mu_lambda(sc, 0.3)
    assert bep(chain, 160.0, (0.0, 0.0)).holds and bep(chain, 160.0, (90.0, 90.0)).holds
    direct = input_impedance(hybrid(chain, np.array([110.0])),
                             environment_impedance(np.array([110.0]), 160.0, 30.0)).real[0]
    assert direct == pytest.approx(-0.393, abs=5e-4)
    verdict = bep(chain, 160.0, (0.0, 90.0))
    assert not verdict.holds
    assert verdict.margin <= direct  # the search finds at least as bad a wall (-0.398)
    assert verdict.worst_stiffness == 160.0  # on the K_e = K_e_max edge


def test_inside_pole_is_minus_infinity():
    # h22 = -1/(1 - 2j) puts the pole of Z_in at Z_e = -1/h22 = 1 - 2j, inside the walls
    # B_e in [0, 3], K_e / w in [0, 5]: the class is not passive at that frequency.
    h = np.array([[[1.0, 1.0], [-1.0, -1.0 / (1 - 2j)]]], dtype=complex)
    value, _, _ = wall_class_minimum(h, np.array([1.0]), 5.0, (0.0, 3.0))
    assert value[0] == -np.inf
    value, _, _ = wall_class_minimum(h, np.array([1.0]), 1.0, (0.0, 3.0))  # K_e / w <= 1
    assert np.isfinite(value[0])


def test_design_takes_the_damper_range():
    # the chain of test_a_damper_between_the_bounds_is_the_worst_wall, through design_report:
    # with dampers up to 90 Ns/m its mu*lam = 0.3 is not BEP at 160 N/m, without it is
    sc = telepass.load_scenario("paper", {"slave.damping": 12.0, "controller.kv": 1.0,
                                          "controller.force_scale": 0.4})  # mu lam = 0.3
    free = design_report(sc, 160.0)["bounded_environment"]
    damped = design_report(sc, 160.0, be_max=90.0)["bounded_environment"]
    assert free["be_max"] == 0.0 and damped["be_max"] == 90.0
    assert free["passive"] is True and damped["passive"] is False
    assert damped["mu_lambda_max"] < 0.3 < free["mu_lambda_max"]


@pytest.mark.parametrize("model", ["continuous", "sampled"])
def test_verdict_with_dampers_never_comes_back_as_ke_max_grows(model):
    # The class grows with K_e_max, and the minimum at each frequency is exact: once BEP fails
    # it fails for every stiffer class (mu lam = 0.2 switches between 1 and 3.2 kN/m, both
    # models).
    chain = chain_with_mu_lambda(PAPER, 0.2, model)
    verdicts = [bep(chain, ke, (0.0, 50.0)).holds for ke in np.geomspace(1e-3, 1e12, 31)]
    first_fail = verdicts.index(False)
    assert 0 < first_fail < len(verdicts)  # not vacuous
    assert verdicts == [True] * first_fail + [False] * (len(verdicts) - first_fail)
