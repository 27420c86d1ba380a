"""Metrics of real dof = 3 kernel runs: the 1-DOF names and numbers, rotated runs' scalars.

nd-spec.md's equivalences 2 and 3 read through the metrics: along x the n-DOF run is the
1-DOF run bit for bit, so every 1-DOF metric is the same number; the same run turned into
the x-y plane (wall normal and set-point along (0.6, 0.8, 0)) has the same scalars to 1e-9
relative and its per-axis peaks are 0.6 and 0.8 of the 1-DOF ones.
"""

import pytest
from tests.unit.nd.embedded import nd_sets

from telepass.config.loading import load_scenario
from telepass.sim.simulate import simulate

TILTED = (0.6, 0.8, 0.0)
SCALARS = ("net_generated_energy", "damper_energy", "energy_balance_min", "energy_balance_max",
           "passivity_margin_min", "position_tracking_rms", "position_drift_rms")


@pytest.fixture(scope="module")
def one():
    return simulate(load_scenario("paper", []))


def test_along_x_every_metric_keeps_its_name_and_number(one):
    nd = simulate(load_scenario("paper", ["dof=3"]))
    assert nd.dof == 3
    for key, value in one.metrics.items():
        assert nd.metrics[key] == value, key
    assert set(nd.metrics) - set(one.metrics) == {"axes", "norm"}
    assert nd.metrics["axes"]["x"]["q_s_peak"] == float(abs(one.q_s).max())
    assert nd.metrics["axes"]["z"]["F_e_peak"] == 0.0


def test_rotated_run_has_the_same_scalars(one):
    nd = simulate(load_scenario("paper", nd_sets(TILTED)))
    for key in SCALARS:
        assert nd.metrics[key] == pytest.approx(one.metrics[key], rel=1e-9), key
    assert ([s["verdict"] for s in nd.metrics["segments"]]
            == [s["verdict"] for s in one.metrics["segments"]])
    peak = float(abs(one.q_s).max())
    for axis, d in zip("xy", TILTED, strict=False):
        assert nd.metrics["axes"][axis]["q_s_peak"] == pytest.approx(d * peak, rel=1e-9)
    norm = nd.metrics["norm"]
    assert norm["F_e_peak"] == pytest.approx(float(abs(one.F_e).max()), rel=1e-9)
    assert norm["slave_path_length"] == pytest.approx(
        float(abs(one.q_s[1:] - one.q_s[:-1]).sum()), rel=1e-9)
