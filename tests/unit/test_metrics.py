"""Run metrics from a hand-made six-sample run (values worked out by hand below)."""

import math

import numpy as np
import pytest

from telepass.kernel import F_PAS, H_ROW, Q_M, Q_S, SIGNALS
from telepass.metrics import RUN_FIELDS, SEGMENT_FIELDS, row_length, summarise

# 10 Hz (T = 0.1 s), wall at q_w = 0, segments from 0 s and 0.3 s, mu = 1.
# contact (q_s < 0):  F T T | F T F
Q_S_ = [0.1, -0.1, -0.2, 0.1, -0.1, 0.2]
Q_M_ = [0.0, 0.01, 0.03, 0.06, 0.10, 0.15]
F_PAS_ = [-1.0, -2.0, 0.0, -3.0, -4.0, -5.0]
H_ = [0.0, -0.5, 0.2, 0.1, -0.3, 0.0]


def _summary(n_valid=6):
    out = np.zeros((len(SIGNALS), 6))
    out[Q_S], out[Q_M], out[F_PAS], out[H_ROW] = Q_S_, Q_M_, F_PAS_, H_
    row = np.zeros(row_length(2))
    summarise(out, n_valid, 6, 10.0, 0.0, np.array([0.0, 0.3]), 1.0, row)
    run = dict(zip(RUN_FIELDS, row[:6], strict=True))
    segs = [dict(zip(SEGMENT_FIELDS, row[6 + 8 * i: 14 + 8 * i], strict=True)) for i in (0, 1)]
    return run, segs


def test_contact_episodes_penetration_and_durations():
    _, (s0, s1) = _summary()
    assert (s0["contact_episodes"], s1["contact_episodes"]) == (1, 1)
    assert (s0["max_penetration"], s1["max_penetration"]) == (0.2, 0.1)
    assert (s0["free.duration"], s0["contact.duration"]) == pytest.approx((0.1, 0.2))
    assert (s1["free.duration"], s1["contact.duration"]) == pytest.approx((0.2, 0.1))


def test_damper_energy_and_rms_per_phase():
    # energy of period k: -F_pas(k) (q_m(k+1) - q_m(k)) = 0.01, 0.04, 0, 0.12, 0.2 (and 0 last)
    run, (s0, s1) = _summary()
    assert s0["free.damper_energy"] == pytest.approx(0.01)
    assert s0["contact.damper_energy"] == pytest.approx(0.04)
    assert s1["free.damper_energy"] == pytest.approx(0.12)
    assert s1["contact.damper_energy"] == pytest.approx(0.2)
    assert run["damper_energy"] == pytest.approx(0.37)
    assert s0["free.damper_force_rms"] == pytest.approx(1.0)
    assert s0["contact.damper_force_rms"] == pytest.approx(math.sqrt((4 + 0) / 2))
    assert s1["free.damper_force_rms"] == pytest.approx(math.sqrt((9 + 25) / 2))
    assert s1["contact.damper_force_rms"] == pytest.approx(4.0)


def test_tracking_balance_range_and_divergence():
    run, _ = _summary()
    # free-space samples 0, 3, 5: mu q_m - q_s = -0.1, -0.04, -0.05
    assert run["position_tracking_rms"] == pytest.approx(math.sqrt((0.01 + 0.0016 + 0.0025) / 3))
    assert (run["energy_balance_min"], run["energy_balance_max"]) == (-0.5, 0.2)
    assert run["diverged"] == 0.0 and math.isnan(run["diverged_at"])
    stopped, _ = _summary(n_valid=4)
    assert stopped["diverged"] == 1.0 and stopped["diverged_at"] == pytest.approx(0.4)
