"""Verdicts on a device pair that is not the paper's: a light, Phantom-like master (0.1 kg,
0.5 Ns/m) and a heavy slave (2 kg, 20 Ns/m), P-F with the paper's Kp, Kv, mu and lam = 0.06.

Where the frequency domain guarantees passivity, no contact may be called unstable: below the
absolute-stability bound of eq. (5), min(4 B_m / (B_s + K_v), B_m (B_s + K_v) / (M_s K_p)) =
min(4 * 0.5 / 100, 0.5 * 100 / (2 * 4000)) = 0.00625, at every stiffness, and inside the BEP
region of eq. (6). These are the cases the old definition (more than one contact episode per
segment) got wrong: single passive rebounds off stiff walls were called instabilities.
"""

import pytest
from tests.linear_contact import check_map_against_linear_model

from telepass.config.loading import load_scenario
from telepass.sim.simulate import simulate
from telepass.studies.complementarity import complementarity, summary_markdown

DEVICE = ["master.mass=0.1", "master.damping=0.5", "slave.mass=2.0", "slave.damping=20.0",
          "controller.force_scale=0.06"]
AS_BOUND = 0.00625  # eq. (5), worked out above


@pytest.fixture(scope="module")
def phantom():
    return load_scenario("paper", DEVICE)


@pytest.fixture(scope="module")
def report(phantom):
    return complementarity(phantom, ke="100:100000:10log")


def test_no_violation_of_the_fd_bounds(report):
    assert report["map"]["violations"] == []
    assert report["onset_beyond_guarantee"]


def test_below_the_absolute_stability_bound_nothing_is_unstable(report):
    m = report["map"]
    below = [a for a, ml in enumerate(m["mu_lambda"]) if ml <= AS_BOUND]
    assert len(below) >= 5  # the default axis reaches well below the bound
    assert m["absolute_stability_mu_lambda_max"] == pytest.approx(AS_BOUND, rel=1e-6)
    for a in below:
        assert all(v not in ("bouncing", "diverged") for v in m["verdicts"][a])


def test_verdicts_agree_with_the_linearised_contact(report, phantom):
    assert check_map_against_linear_model(phantom, report) > 10


def test_the_default_mu_lambda_axis_is_centred_on_the_design(report, phantom):
    m = report["map"]
    ml = 0.75 * 0.06
    assert m["mu_lambda"][0] < AS_BOUND < ml < m["mu_lambda"][-1]


def test_a_single_rebound_off_a_stiff_wall_is_decaying_not_unstable(phantom):
    # mu*lam = 0.002, far below eq. (5), on a 1e5 N/m wall: the impact rebounds once
    sc = load_scenario(phantom, ["controller.force_scale=0.002666",
                                 "environment.segments.0.stiffness=1e5",
                                 "environment.segments.1.stiffness=1e5"])
    for seg in simulate(sc, "none").metrics["segments"]:
        assert seg["verdict"] == "decaying"
        (press,) = seg["presses"]
        assert press["rebounds"] == 1 and press["contact_episodes"] == 2


def test_two_presses_in_one_segment_are_two_presses():
    # the paper scenario with the set-point twice as fast (0.32 Hz, a press every 3.1 s):
    # presses at about 2.1 and 5.3 s in the first segment, 8.4, 11.5 and 14.6 s in the second
    sc = load_scenario("paper", ["human.setpoint.frequency=0.32"])
    segments = simulate(sc, "none").metrics["segments"]
    assert [s["press_count"] for s in segments] == [2, 3]
    assert [round(p["start"]) for s in segments for p in s["presses"]] == [2, 5, 8, 12, 15]
    assert [p["verdict"] for p in segments[0]["presses"]] == ["stable", "stable"]
    assert segments[0]["verdict"] == "stable"


def test_a_wall_never_reached_is_no_evidence(phantom):
    far = load_scenario(phantom, ["environment.wall_position=-2.0"])
    report = complementarity(far, ke="1000,100000", mu_lambda="0.001,10")
    m = report["map"]
    assert len(m["no_contact"]) == 4 and m["violations"] == []
    assert all(v == "no-contact" for row in m["verdicts"] for v in row)
    assert report["instability_onset_ke"] is None
    assert all(e["none_stable"] is None for e in report["per_ke"])
    assert "4 map points gave no evidence" in summary_markdown(report)


def test_fast_taps_are_separate_presses_not_one_bouncing_press():
    # an operator tapping at 1 Hz withdraws for about 0.9 s between taps: each tap is a press
    # (found by an independent review: a gap from the grip period merged them)
    segments = simulate(load_scenario("paper", ["human.setpoint.frequency=1.0"]),
                        "none").metrics["segments"]
    assert [s["press_count"] for s in segments] == [7, 8]
    assert all(s["verdict"] == "stable" for s in segments)


def test_a_delayed_position_force_chain_bounces():
    # 50 ms one way: the slave is thrown off 148 mm after a 20 mm impact on the 2000 N/m wall
    # and comes back faster than it hit; a single rebound per press is enough to call it
    segments = simulate(load_scenario("paper", ["channel.delay=0.05"]), "none").metrics[
        "segments"]
    for s in segments:
        (press,) = s["presses"]
        assert press["verdict"] == "bouncing"
        assert press["restitution"] > 1.0 or press["impact_ratio"] >= 0.9
