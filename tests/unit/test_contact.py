"""Contact verdicts on hand-made slave trajectories (1 kHz, wall at q_w = 0, one segment).

Each trajectory is a list of phases: a flight of given length and height (a half sine above
the wall) or a contact of given length and peak penetration (a half sine into it); a half
sine of size p over n samples is entered and left at about p pi / n samples, so an impact's
speed is p pi / n * 1000 m/s. The expected press counts, rebounds and verdicts follow from the
rules in `telepass.metrics.contact` with press_gap = 0.3 s, rebound_fraction = 5 %, rebound_floor =
1 um, decay_ratio = 0.9.
"""

import math

import numpy as np
import pytest

from telepass.config.loading import load_scenario
from telepass.metrics.contact import (
    PRESS_FIELDS,
    VERDICTS,
    classify,
    contact_parameters,
    default_press_gap,
    press_table,
)

RATE = 1000.0
PARAMS = np.array([0.3, 0.05, 1e-6, 0.9])
APPROACH = ("flight", 1000, 0.3)
WITHDRAW = ("flight", 1000, 0.3)


class Trajectory:
    """Slave positions `q` and their true velocities `v` (the half sines' derivatives)."""

    def __init__(self, q, v):
        self.q, self.v = q, v

    def __getitem__(self, part):
        return Trajectory(self.q[part], self.v[part])

    def __len__(self):
        return len(self.q)


def trajectory(*phases):
    positions, velocities = [], []
    for kind, n, size in phases:
        angle = np.pi * (np.arange(n) + 0.5) / n
        sign = 1.0 if kind == "flight" else -1.0
        positions.append(sign * size * np.sin(angle))
        velocities.append(sign * size * np.pi / n * RATE * np.cos(angle))
    return Trajectory(np.concatenate(positions), np.concatenate(velocities))


def presses(traj, diverged=False, q_m=None, F_h=None, pushing=(), starts=(0.0,)):
    q_s, v_s = traj.q, traj.v
    n = len(q_s)
    q_m = np.zeros(n) if q_m is None else q_m
    v_m = np.diff(q_m, prepend=q_m[0]) * RATE
    F_h = np.zeros(n) if F_h is None else F_h
    table = np.full((n // 2 + 1, len(PRESS_FIELDS)), np.nan)
    count = press_table(q_s, v_s, q_m, v_m, F_h, np.asarray(pushing, dtype=bool), n, diverged,
                        RATE, 0.0, np.array(starts), PARAMS, table)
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
    # heights 2, 1, 0.6 mm (all above 5 % of 10 mm): ratios 0.5 and 0.6, below 0.9; impacts
    # at 0.31, 0.19, 0.16 m/s (ratios 0.6, 0.83); then 1 s of steady contact
    (p,) = presses(trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 60, 2e-3),
                              ("contact", 100, 0.006), ("flight", 40, 1e-3),
                              ("contact", 60, 0.003), ("flight", 30, 6e-4),
                              ("contact", 1000, 0.01), WITHDRAW))
    assert verdicts([p]) == ["decaying"]
    assert p["rebounds"] == 3 and p["contact_episodes"] == 4
    assert p["max_rebound"] == pytest.approx(2e-3, rel=1e-3)  # a sampled half sine
    assert p["rebound_ratio"] == pytest.approx(0.6, rel=1e-3)
    assert p["impact_ratio"] == pytest.approx(0.3 / 60 / (0.6 / 100), rel=0.02)  # 0.83
    assert p["restitution"] < 0.5  # each contact lets the slave go slower than it came


def test_a_single_rebound_of_an_impact_is_decaying():
    (p,) = presses(trajectory(APPROACH, ("contact", 50, 0.01), ("flight", 30, 1e-3),
                              ("contact", 100, 0.01), WITHDRAW))
    assert verdicts([p]) == ["decaying"] and p["rebounds"] == 1
    assert math.isnan(p["rebound_ratio"])


def test_a_rebound_as_high_as_the_one_before_is_bouncing():
    # 1 mm then 2 mm: ratio 2 >= 0.9, although the contact settles afterwards
    (p,) = presses(trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 40, 1e-3),
                              ("contact", 100, 0.006), ("flight", 60, 2e-3),
                              ("contact", 1000, 0.01), WITHDRAW))
    assert verdicts([p]) == ["bouncing"]
    assert p["rebound_ratio"] == pytest.approx(2.0, rel=1e-3)


def test_an_impact_as_fast_as_the_one_before_is_bouncing_even_after_one_rebound():
    # re-entry at 0.01 pi / 50 = 0.63 m/s after entering at 0.31 m/s: the chain threw the slave
    # back harder than it came (a delayed P-F chain does this), however few the rebounds
    (p,) = presses(trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 60, 2e-3),
                              ("contact", 50, 0.01), WITHDRAW))
    assert verdicts([p]) == ["bouncing"] and p["rebounds"] == 1
    assert p["impact_ratio"] == pytest.approx(2.0, rel=0.02)


def test_a_contact_that_returns_more_speed_than_it_took_is_bouncing():
    # enters at 0.01 pi / 100 = 0.31 m/s, leaves at 0.003 pi / 20 = 0.47 m/s: restitution 1.5
    (p,) = presses(trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 20, 3e-3),
                              ("contact", 200, 0.005), WITHDRAW))
    assert verdicts([p]) == ["bouncing"] and p["rebounds"] == 1
    assert p["restitution"] == pytest.approx(1.5, rel=0.05)


def _shrinking(settle):
    # 3, 2, 1.5, 1 mm: ratios 0.67, 0.75, 0.67 (all shrinking), impacts shrinking too (0.31,
    # 0.22, 0.14, 0.09 m/s), then `settle` samples of a shallow contact
    return trajectory(APPROACH, ("contact", 100, 0.01), ("flight", 60, 3e-3),
                      ("contact", 100, 0.007), ("flight", 60, 2e-3),
                      ("contact", 100, 0.0045), ("flight", 50, 1.5e-3),
                      ("contact", 100, 0.003), ("flight", 40, 1e-3),
                      ("contact", settle, 0.001), WITHDRAW)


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
    # the same long flight while the operator keeps pushing is a rebound: one press
    pushing = np.ones(len(two), dtype=bool)
    (p,) = presses(two, pushing=pushing)
    assert p["rebounds"] == 1 and p["max_rebound"] == pytest.approx(0.2, rel=1e-4)
    # the operator withdraws for part of the flight: a withdrawal again
    pushing[1600:1700] = False
    assert len(presses(two, pushing=pushing)) == 2
    # a 0.2 s flight (shorter than the 0.3 s gap) is a rebound inside one press instead
    one = trajectory(APPROACH, ("contact", 500, 0.01), ("flight", 200, 0.005),
                     ("contact", 500, 0.01), WITHDRAW)
    (p,) = presses(one)
    assert p["rebounds"] == 1


def test_a_segment_boundary_ends_a_press_and_the_run_end_leaves_it_incomplete():
    q_s = trajectory(APPROACH, ("contact", 800, 0.01), WITHDRAW)
    first, second = presses(q_s, starts=(0.0, 1.4))  # the wall changes 400 samples in
    assert (first["segment"], first["end"], second["segment"], second["start"]) == (0, 1400, 1,
                                                                                   1400)
    assert first["complete"] == second["complete"] == 1.0
    (cut,) = presses(q_s[:1500])  # the run ends in contact
    assert cut["complete"] == 0.0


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


def test_felt_stiffness_separates_the_wall_from_the_master_inertia_and_friction():
    # in contact the master moves as a sine into the wall and the operator feels
    # -F_h = 300 N/m (q_m0 - q_m) + M_m a_m + B v_m + 1 N (M_m = 0.64 kg, B = 3.4 Ns/m, eq. 1):
    # the fit returns the 300 N/m, which a plain slope of -F_h against q_m does not
    q_s = trajectory(APPROACH, ("contact", 400, 0.01), WITHDRAW)
    q_m = np.zeros(len(q_s))
    t = np.arange(400) / RATE
    q_m[1000:1400] = -0.02 * np.sin(2 * np.pi * 2.5 * t) - 0.01 * t
    v_m = np.diff(q_m, prepend=q_m[0]) * RATE
    a_m = np.diff(v_m, prepend=v_m[0]) * RATE
    F_h = -(300.0 * (q_m[1000] - q_m) + 0.64 * a_m + 3.4 * v_m + 1.0)
    (p,) = presses(q_s, q_m=q_m, F_h=F_h)
    assert p["felt_stiffness"] == pytest.approx(300.0, rel=1e-6)
    dq = q_m[1000:1400] - q_m[1000]
    naive = -np.polyfit(dq, -F_h[1000:1400], 1)[0]
    assert abs(naive - 300.0) > 30.0  # what the inertia does to a one-term slope


def test_classify_reports_the_largest_successive_ratio():
    # rows: height, end sample, restitution, impact ratio; the last is below the threshold
    flights = np.array([[4e-3, 100, 0.3, 0.5], [1e-3, 200, 0.4, 0.6], [8e-4, 300, 0.2, 0.7],
                        [1e-9, 400, 5.0, 5.0]])
    verdict, n, highest, ratio, e, impact = classify(flights, 4, 0.01, 0, 2000, PARAMS)
    assert (VERDICTS[verdict], n, highest) == ("decaying", 3, 4e-3)
    assert ratio == pytest.approx(0.8)  # max(1/4, 0.8/1)
    assert (e, impact) == (0.4, 0.7)  # the chatter's 5.0 does not count


def test_default_gap_is_four_periods_of_the_slave_position_loop():
    sc = load_scenario("paper")  # M_s = 0.61 kg, Kp = 4000 N/m: 2 pi sqrt(0.61/4000) = 77.6 ms
    assert default_press_gap(sc) == pytest.approx(4 * 2 * math.pi * math.sqrt(0.61 / 4000))
    assert default_press_gap(sc) == pytest.approx(0.3103, abs=1e-4)
    custom = load_scenario("paper", ["contact.press_gap=0.5", "contact.rebound_fraction=0.1"])
    assert contact_parameters(custom).tolist() == [0.5, 0.1, 1e-6, 0.9]
