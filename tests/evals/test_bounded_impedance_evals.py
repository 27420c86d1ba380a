"""Evals: bounded-impedance absolute stability against Llewellyn's on random chains."""

from hypothesis import given, settings
from hypothesis import strategies as st

import telepass
from telepass.analysis.bounded_impedance import bounded_impedance_limit, bounded_impedance_llewellyn
from telepass.analysis.criteria import llewellyn
from telepass.analysis.design import absolute_stability_limit
from telepass.analysis.twoport import Chain

PAPER = telepass.load_scenario("paper")
CHAINS = dict(
    M_s=st.floats(0.1, 2.0), B_m=st.floats(0.5, 20.0), B_s=st.floats(0.5, 20.0),
    kp=st.floats(100.0, 1e4), kv=st.floats(1.0, 100.0), lam=st.floats(0.02, 1.0),
    ctype=st.sampled_from(["position-force", "position-position"]))


def _scenario(M_s, B_m, B_s, kp, kv, lam, ctype):
    return telepass.load_scenario(PAPER, {
        "slave.mass": M_s, "master.damping": B_m, "slave.damping": B_s, "controller.kp": kp,
        "controller.kv": kv, "controller.force_scale": lam, "controller.type": ctype})


@settings(max_examples=25, deadline=None)
@given(**CHAINS)
def test_zero_known_parts_equal_llewellyn_exactly(**kw):
    chain = Chain.from_scenario(_scenario(**kw))
    assert bounded_impedance_llewellyn(chain, 0.0, 0.0) == llewellyn(chain)


@settings(max_examples=12, deadline=None)
@given(**CHAINS, b_h=st.floats(0.0, 20.0), b_e=st.floats(0.0, 50.0))
def test_a_known_damping_is_never_more_conservative(b_h, b_e, **kw):
    sc = _scenario(**kw)
    chain = Chain.from_scenario(sc)
    if llewellyn(chain).holds:
        assert bounded_impedance_llewellyn(chain, b_h, b_e).holds
    plain = absolute_stability_limit(sc)
    bounded = bounded_impedance_limit(sc, b_h, b_e)
    assert bounded is None or (plain is not None and bounded >= plain * (1 - 1e-6))
