"""Contact verdicts on hand-made slave trajectories (1 kHz, wall at q_w = 0, one segment).

Each trajectory is a list of phases: a flight of given length and height (a half sine above
the wall) or a contact of given length and peak penetration (a half sine into it). The
expected press counts, rebounds and verdicts follow from the rules in `telepass.contact`
with press_gap = 0.3 s, rebound_fraction = 5 %, rebound_floor = 1 um, decay_ratio = 0.9.
"""

import math

import numpy as np
import pytest

from telepass.contact import (
    PRESS_FIELDS,
    VERDICTS,
    classify,
    contact_parameters,
    default_press_gap,
    press_table,
)
from telepass.loading import load_scenario

RATE = 1000.0
PARAMS = np.array([0.3, 0.05, 1e-6, 0.9])
APPROACH = ("flight", 1000, 0.3)
WITHDRAW = ("flight", 1000, 0.3)


def trajectory(*phases):
    parts = []
    for kind, n, size in phases:
        bump = size * np.sin(np.pi * (np.arange(n) + 0.5) / n)
        parts.append(bump if kind == "flight" else -bump)
    return np.concatenate(parts)


def presses(q_s, diverged=False, q_m=None, F_h=None):
    n = len(q_s)
    q_m = np.zeros(n) if q_m is None else q_m
    F_h = np.zeros(n) if F_h is None else F_h
    table = np.full((n // 2 + 1, len(PRESS_FIELDS)), np.nan)
    count = press_table(q_s, q_m, F_h, n, diverged, RATE, 0.0, np.array([0.0]), PARAMS, table)
    return [dict(zip(PRESS_FIELDS, row, strict=True)) for row in table[:count]]


def verdicts(found):
    return [VERDICTS[int(p["verdict"])] for p in found]


def test_a_press_without_rebound_is_stable():
    (p,) = presses(trajectory(APPROACH, ("contact", 800, 0.01), WITHDRAW))
    assert verdicts([p]) == ["stable"]
    assert (p["rebounds"], p["max_rebound"], p["contact_episodes"]) == (0, 0.0, 1)
    assert p["peak_penetration"] == pytest.approx(0.01, rel=1e-5)
    assert (p["start"], p["end"]) == (1000, 1800)  # sample indices: first contact, end + 1


def test_shrinking_rebounds_then_a_settled_contact_are_decaying():
    # heights 2, 1, 0.6 mm (all above 5 % of 10 mm): ratios 0.5 and 0.6, below 0.9; then 1 s
    # of steady contact
    (p,) = presses(trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 60, 2e-3),
                              ("contact", 100, 0.01), ("flight", 40, 1e-3),
                              ("contact", 100, 0.01), ("flight", 30, 6e-4),
                              ("contact", 1000, 0.01), WITHDRAW))
    assert verdicts([p]) == ["decaying"]
    assert p["rebounds"] == 3 and p["contact_episodes"] == 4
    assert p["max_rebound"] == pytest.approx(2e-3, rel=1e-3)  # a sampled half sine
    assert p["rebound_ratio"] == pytest.approx(0.6, rel=1e-3)


def test_a_single_rebound_of_an_impact_is_decaying():
    (p,) = presses(trajectory(APPROACH, ("contact", 50, 0.01), ("flight", 30, 1e-3),
                              ("contact", 100, 0.01), WITHDRAW))
    assert verdicts([p]) == ["decaying"] and p["rebounds"] == 1
    assert math.isnan(p["rebound_ratio"])


def test_a_rebound_as_high_as_the_one_before_is_bouncing():
    # 1 mm then 2 mm: ratio 2 >= 0.9, although the contact settles afterwards
    (p,) = presses(trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 40, 1e-3),
                              ("contact", 100, 0.01), ("flight", 60, 2e-3),
                              ("contact", 1000, 0.01), WITHDRAW))
    assert verdicts([p]) == ["bouncing"]
    assert p["rebound_ratio"] == pytest.approx(2.0, rel=1e-3)


def _shrinking(settle):
    # 3, 2, 1.5, 1 mm: ratios 0.67, 0.75, 0.67 (all shrinking), then `settle` samples of contact
    return trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 60, 3e-3),
                      ("contact", 100, 0.01), ("flight", 60, 2e-3),
                      ("contact", 100, 0.01), ("flight", 50, 1.5e-3),
                      ("contact", 100, 0.01), ("flight", 40, 1e-3),
                      ("contact", settle, 0.01), WITHDRAW)


def test_rebounds_that_keep_coming_to_the_end_of_the_press_are_bouncing():
    # the press lasts 610 samples + settle; the last rebound ends `settle` samples before its end
    assert verdicts(presses(_shrinking(settle=100))) == ["bouncing"]  # 100 < 710 / 4
    assert verdicts(presses(_shrinking(settle=400))) == ["decaying"]  # 400 > 1010 / 4


def test_separations_below_the_threshold_are_not_rebounds():
    # 0.2 mm is 2 % of the 10 mm penetration, under the 5 % threshold: chatter, not a rebound
    (p,) = presses(trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 20, 2e-4),
                              ("contact", 100, 0.01), ("flight", 20, 2e-4),
                              ("contact", 500, 0.01), WITHDRAW))
    assert verdicts([p]) == ["stable"] and p["rebounds"] == 0 and p["contact_episodes"] == 3


def test_the_absolute_floor_applies_to_shallow_presses():
    # peak 10 um: 5 % is 0.5 um, but the floor is 1 um, so a 0.8 um separation is no rebound
    shallow = trajectory(APPROACH, ("contact", 100, 1e-5), ("flight", 20, 8e-7),
                         ("contact", 100, 1e-5), WITHDRAW)
    assert verdicts(presses(shallow)) == ["stable"]


def test_flights_longer_than_the_gap_separate_presses():
    two = trajectory(APPROACH, ("contact", 500, 0.01), ("flight", 1000, 0.2),
                     ("contact", 500, 0.01), WITHDRAW)
    found = presses(two)
    assert verdicts(found) == ["stable", "stable"]
    # a 0.2 s flight (shorter than the 0.3 s gap) is a rebound inside one press instead
    one = trajectory(APPROACH, ("contact", 500, 0.01), ("flight", 200, 0.005),
                     ("contact", 500, 0.01), WITHDRAW)
    (p,) = presses(one)
    assert p["rebounds"] == 1


def test_no_contact_gives_no_press():
    assert presses(trajectory(("flight", 3000, 0.3))) == []


def test_a_run_that_diverges_during_a_press_marks_it_diverged():
    # the run stops 50 samples into a flight (shorter than the gap): the press diverged
    q_s = trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 60, 3e-3),
                     ("contact", 100, 0.01), ("flight", 100, 0.5))[:-50]
    assert verdicts(presses(q_s, diverged=True)) == ["diverged"]
    # diverging long after the press ended (1 s of flight) leaves the press's own verdict
    later = trajectory(APPROACH, ("contact", 500, 0.01), ("flight", 1000, 0.3))
    assert verdicts(presses(later, diverged=True)) == ["stable"]


def test_felt_stiffness_is_the_slope_of_felt_force_against_master_position():
    # in contact q_m goes down 0 -> -0.02 m and the human force is F_h = 300 (q_m - q_m0):
    # the felt force -F_h rises 300 N per metre of master travel into the wall
    q_s = trajectory(APPROACH, ("contact", 400, 0.01), WITHDRAW)
    q_m = np.zeros_like(q_s)
    q_m[1000:1400] = np.linspace(0.0, -0.02, 400)
    F_h = 300.0 * q_m
    (p,) = presses(q_s, q_m=q_m, F_h=F_h)
    assert p["felt_stiffness"] == pytest.approx(300.0, rel=1e-9)


def test_classify_reports_the_largest_successive_ratio():
    heights = np.array([4e-3, 1e-3, 8e-4, 1e-9])  # the last is below the threshold
    recontacts = np.array([100, 200, 300, 400])
    verdict, n, highest, ratio = classify(heights, recontacts, 4, 0.01, 0, 2000, PARAMS)
    assert (VERDICTS[verdict], n, highest) == ("decaying", 3, 4e-3)
    assert ratio == pytest.approx(0.8)  # max(1/4, 0.8/1)


def test_default_gap_is_the_longer_of_slave_loop_and_grip_periods():
    # paper: slave loop 2 pi sqrt(0.61 / 4000) = 77.6 ms (x 4 = 0.310 s); grip 2 pi sqrt(0.64 /
    # 20) = 1.124 s, the longer
    sc = load_scenario("paper")
    assert default_press_gap(sc) == pytest.approx(2 * math.pi * math.sqrt(0.64 / 20))
    assert default_press_gap(sc) == pytest.approx(1.1240, abs=1e-4)
    # a firm grip (2000 N/m on 0.64 kg: 0.112 s) leaves the slave loop's four periods
    firm = load_scenario("paper", ["human.stiffness=2000"])
    assert default_press_gap(firm) == pytest.approx(4 * 2 * math.pi * math.sqrt(0.61 / 4000))
    custom = load_scenario("paper", ["contact.press_gap=0.5", "contact.rebound_fraction=0.1"])
    assert contact_parameters(custom).tolist() == [0.5, 0.1, 1e-6, 0.9]
