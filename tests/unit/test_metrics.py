"""Run metrics from a hand-made six-sample run (values worked out by hand below)."""

import math

import numpy as np
import pytest

from telepass.config.loading import load_scenario
from telepass.metrics.contact import PRESS_FIELDS, VERDICTS
from telepass.metrics.summary import RUN_FIELDS, SEGMENT_FIELDS, metrics_dict, row_length, summarise
from telepass.sim.signals import (
    F_E,
    F_H,
    F_PAS,
    H_ROW,
    MARGIN_M,
    MARGIN_S,
    Q_M,
    Q_S,
    SIGNALS,
    UNPAID_M,
    UNPAID_S,
)

# 10 Hz (T = 0.1 s), wall at q_w = 0, segments from 0 s and 0.3 s, mu = 1, lam = 0.5;
# press_gap 0.15 s (1.5 samples), rebound threshold 5 % of the peak, floor 1 um, ratio 0.9.
# contact (q_s < 0):  F T T | F T F   -> a press over samples 1-2, ended by the segment
# boundary at 0.3 s (the wall changes), and one at sample 4 that the end of the run cuts off
Q_S_ = [0.1, -0.1, -0.2, 0.1, -0.1, 0.2]
Q_M_ = [0.0, 0.01, 0.03, 0.06, 0.10, 0.15]
F_PAS_ = [-1.0, -2.0, 0.0, -3.0, -4.0, -5.0]
H_ = [0.0, -0.5, 0.2, 0.1, -0.3, 0.0]
F_H_ = [-1.0, -2.0, -4.0, -1.0, -2.0, 0.0]  # the force felt is -F_h
F_E_ = [0.0, 2.0, 4.0, 0.0, 2.0, 0.0]
# (sample_rate, q_w, mu, lam, forward delay in samples, press_gap, rebound share, floor, ratio)
PARAMS = np.array([10.0, 0.0, 1.0, 0.5, 0.0, 0.15, 0.05, 1e-6, 0.9])


def _summary(n_valid=6, params=PARAMS, margins=None):
    out = np.zeros((len(SIGNALS), 6))
    if margins is not None:
        out[MARGIN_M], out[MARGIN_S], out[UNPAID_M], out[UNPAID_S] = margins
    out[Q_S], out[Q_M], out[F_PAS], out[H_ROW] = Q_S_, Q_M_, F_PAS_, H_
    out[F_H], out[F_E] = F_H_, F_E_
    row = np.zeros(row_length(2))
    presses = np.zeros((4, len(PRESS_FIELDS)))
    n = summarise(out, n_valid, 6, np.array([0.0, 0.3]), params, np.zeros(0), row, presses)
    run = dict(zip(RUN_FIELDS, row[:len(RUN_FIELDS)], strict=True))
    width = len(SEGMENT_FIELDS)
    segs = [dict(zip(SEGMENT_FIELDS, row[len(RUN_FIELDS) + width * i:][:width], strict=True))
            for i in (0, 1)]
    return run, segs, presses[:n]


def test_contact_episodes_penetration_and_durations():
    _, (s0, s1), _ = _summary()
    assert (s0["contact_episodes"], s1["contact_episodes"]) == (1, 1)
    assert (s0["max_penetration"], s1["max_penetration"]) == (0.2, 0.1)
    assert (s0["free.duration"], s0["contact.duration"]) == pytest.approx((0.1, 0.2))
    assert (s1["free.duration"], s1["contact.duration"]) == pytest.approx((0.2, 0.1))


def test_a_segment_boundary_ends_a_press():
    # the 0.1 s flight at sample 3 would be a rebound, but the wall changes at 0.3 s
    _, segs, presses = _summary()
    assert len(presses) == 2
    first, second = (dict(zip(PRESS_FIELDS, p, strict=True)) for p in presses)
    assert (first["segment"], first["start"], first["end"], first["complete"]) == (0, 1, 3, 1)
    assert (second["segment"], second["start"], second["end"], second["complete"]) == (1, 4, 5,
                                                                                     0)
    assert (first["rebounds"], first["peak_penetration"]) == (0, 0.2)
    for s in segs:
        assert VERDICTS[int(s["verdict"])] == "stable"
        assert (s["press_count"], s["rebounds"], s["max_rebound"]) == (1, 0, 0.0)


def test_damper_energy_and_rms_per_phase():
    # energy of period k: -F_pas(k) (q_m(k+1) - q_m(k)) = 0.01, 0.04, 0, 0.12, 0.2 (and 0 last)
    run, (s0, s1), _ = _summary()
    assert s0["free.damper_energy"] == pytest.approx(0.01)
    assert s0["contact.damper_energy"] == pytest.approx(0.04)
    assert s1["free.damper_energy"] == pytest.approx(0.12)
    assert s1["contact.damper_energy"] == pytest.approx(0.2)
    assert run["damper_energy"] == pytest.approx(0.37)
    assert s0["free.damper_force_rms"] == pytest.approx(1.0)
    assert s0["contact.damper_force_rms"] == pytest.approx(math.sqrt((4 + 0) / 2))
    assert s1["free.damper_force_rms"] == pytest.approx(math.sqrt((9 + 25) / 2))
    assert s1["contact.damper_force_rms"] == pytest.approx(4.0)


def test_transparency_per_segment_and_phase():
    # e_q = mu q_m - q_s; felt = -F_h; e_F = felt - lam F_e; share = RMS(F_pas) / RMS(F_h)
    _, (s0, s1), _ = _summary()
    # segment 0, free: sample 0: e_q = -0.1, felt 1, e_F = 1, F_pas = -1
    assert s0["free.position_tracking_rms"] == pytest.approx(0.1)
    assert (s0["free.felt_force_rms"], s0["free.force_tracking_rms"]) == (1.0, 1.0)
    assert s0["free.damper_share"] == pytest.approx(1.0)
    # segment 0, contact: samples 1, 2: e_q = 0.11, 0.23; felt 2, 4; e_F = 1, 2; F_pas -2, 0
    assert s0["contact.position_tracking_rms"] == pytest.approx(math.sqrt((0.0121 + 0.0529) / 2))
    assert s0["contact.felt_force_rms"] == pytest.approx(math.sqrt(10))
    assert s0["contact.force_tracking_rms"] == pytest.approx(math.sqrt(2.5))
    assert s0["contact.damper_share"] == pytest.approx(math.sqrt(2 / 10))
    # segment 1, free: samples 3, 5: e_q = -0.04, -0.05; felt 1, 0; e_F = 1, 0; F_pas -3, -5
    assert s1["free.position_tracking_rms"] == pytest.approx(math.sqrt((0.0016 + 0.0025) / 2))
    assert s1["free.force_tracking_rms"] == pytest.approx(math.sqrt(0.5))
    assert s1["free.damper_share"] == pytest.approx(math.sqrt(17 / 0.5))
    # fewer than three contact samples per segment: no stiffness can be fitted
    assert math.isnan(s0["contact.felt_stiffness"]) and math.isnan(s1["contact.felt_stiffness"])


def test_tracking_balance_range_and_divergence():
    run, _, _ = _summary()
    # free-space samples 0, 3, 5: mu q_m - q_s = -0.1, -0.04, -0.05
    assert run["position_tracking_rms"] == pytest.approx(math.sqrt((0.01 + 0.0016 + 0.0025) / 3))
    assert (run["energy_balance_min"], run["energy_balance_max"]) == (-0.5, 0.2)
    assert run["diverged"] == 0.0 and math.isnan(run["diverged_at"])
    stopped, segs, presses = _summary(n_valid=4)
    assert stopped["diverged"] == 1.0 and stopped["diverged_at"] == pytest.approx(0.4)
    # the run stopped at sample 4 (t = 0.4 s), in segment 1, after the first press had ended
    # at the segment boundary
    assert VERDICTS[int(presses[0][PRESS_FIELDS.index("verdict")])] == "stable"
    assert [VERDICTS[int(s["verdict"])] for s in segs] == ["stable", "diverged"]


def test_metrics_dict_turns_undefined_values_into_null_and_flags_overflow():
    sc = load_scenario("paper")
    row = np.zeros(row_length(2))
    row[len(RUN_FIELDS) + SEGMENT_FIELDS.index("contact.felt_stiffness")] = math.nan
    clean = metrics_dict(row, sc)
    assert clean["segments"][0]["contact"]["felt_stiffness"] is None
    assert clean["non_finite"] is False  # an undefined stiffness is not an overflow
    row[RUN_FIELDS.index("damper_energy")] = math.inf
    flagged = metrics_dict(row, sc)
    assert flagged["damper_energy"] is None and flagged["non_finite"] is True
    assert flagged["segments"][0]["verdict"] == "no-contact"


def test_position_drift_compares_the_slave_with_the_master_one_delay_ago():
    # one sample of forward delay, mu = 1: e(k) = q_m(k-1) - q_s(k), q_m(0) before the first:
    # -0.1, 0.1, 0.21, -0.07, 0.16, -0.1 -> RMS sqrt(0.1046 / 6) = 0.13204, final -0.1
    params = PARAMS.copy()
    params[4] = 1.0
    run, _, _ = _summary(params=params)
    assert run["position_drift_rms"] == pytest.approx(math.sqrt(0.1046 / 6))
    assert run["position_drift_final"] == pytest.approx(-0.1)


def test_margin_and_unpaid_energy_of_both_ports():
    margins = ([0.0, -0.1, 0.2, 0.3, 0.1, 0.0], [0.5, 0.4, -0.25, 0.0, 0.0, 0.1],
               [0.0, 0.1, 0.1, 0.1, 0.1, 0.1], [0.0, 0.0, 0.25, 0.25, 0.25, 0.3])
    run, _, _ = _summary(margins=margins)
    assert run["passivity_margin_min"] == -0.25  # the slave's, at sample 2
    assert (run["unpaid_energy.master"], run["unpaid_energy.slave"]) == (0.1, 0.3)  # final
