"""Metrics of dof > 1 runs: the 1-DOF RUN dict along the normal, axes, norm, walls, limits.

The runs are real 1-DOF paper runs embedded along a direction (`tests.unit.nd.embedded`), so
every expected number is the 1-DOF run's own, computed here independently with numpy.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from tests.unit.nd.embedded import embed, paper_run

from telepass.config.loading import load_scenario
from telepass.metrics.contact_nd import paper_wall_row, wall_history, wall_presses, wall_traces
from telepass.metrics.device_limits import device_limits
from telepass.metrics.summary import run_summary
from telepass.sim.contact_forces import wall_row
from telepass.sim.setpoints_nd import trajectory
from telepass.sim.signals import SIGNALS

TILTED = (0.6, 0.8, 0.0)  # a unit vector in the x-y plane (3-4-5)


@pytest.fixture(scope="module")
def run():
    return paper_run()


def _peak(x):
    return float(np.abs(x).max())


def test_along_x_every_1dof_metric_is_the_1dof_runs(run):
    e = embed(run, (1.0, 0.0, 0.0))
    for key, value in run.metrics.items():
        assert e.metrics[key] == value, key  # bit for bit, net_generated_energy included
    axes = e.metrics["axes"]
    assert axes["x"]["q_s_peak"] == _peak(run.q_s)
    assert axes["x"]["F_e_rms"] == math.sqrt(np.mean(run.F_e ** 2))
    assert all(v == 0.0 for axis in ("y", "z") for v in axes[axis].values())
    norm = e.metrics["norm"]
    assert norm["slave_path_length"] == pytest.approx(np.abs(np.diff(run.q_s)).sum(), rel=1e-12)
    assert norm["position_error_peak"] == pytest.approx(_peak(0.75 * run.q_m - run.q_s),
                                                        rel=1e-12)


def test_tilted_run_splits_per_axis_and_keeps_its_norms(run):
    e = embed(run, TILTED)
    one = run.metrics
    assert [s["verdict"] for s in e.metrics["segments"]] == [s["verdict"]
                                                              for s in one["segments"]]
    assert e.metrics["net_generated_energy"] == pytest.approx(one["net_generated_energy"],
                                                              rel=1e-9)
    for axis, d in zip("xy", TILTED, strict=False):
        assert e.metrics["axes"][axis]["q_m_peak"] == pytest.approx(d * _peak(run.q_m),
                                                                    rel=1e-15)
        assert e.metrics["axes"][axis]["F_s_peak"] == pytest.approx(d * _peak(run.F_s),
                                                                    rel=1e-15)
    norm = e.metrics["norm"]
    assert norm["F_e_peak"] == pytest.approx(_peak(run.F_e), rel=1e-12)
    assert norm["master_path_length"] == pytest.approx(np.abs(np.diff(run.q_m)).sum(),
                                                       rel=1e-12)
    rms = math.sqrt(np.mean((0.75 * run.q_m - run.q_s) ** 2))
    assert norm["position_error_rms"] == pytest.approx(rms, rel=1e-12)


def test_device_limits_per_axis_norm_radius_and_box(run):
    sets = ["master.workspace_radius=0.3", "master.max_force_norm=5",
            "slave.workspace_box=[0.2, 0.2, 0.2]", "slave.max_force=[8, 8, 8]"]
    e = embed(run, TILTED, tuple(sets))
    limits = device_limits(e.scenario, e.series)
    master, slave = limits["master"], limits["slave"]
    # |d q_m| = |q_m|: the 1-DOF stroke (0.39 m) against the 0.3 m radius
    assert master["workspace"]["peak_excursion"] == pytest.approx(_peak(run.q_m), rel=1e-15)
    assert master["workspace"]["exceeded"]
    command_m = run.F_m + run.F_pas
    assert master["max_force_norm"]["peak_command"] == pytest.approx(_peak(command_m), rel=1e-15)
    assert master["max_force_norm"]["exceeded"] == (_peak(command_m) > 5.0)
    # the slave's box: 0.6 and 0.8 of its 0.295 m stroke, only y beyond 0.2 m
    box = slave["workspace"]
    assert box["peak_excursion"][0] == pytest.approx(0.6 * _peak(run.q_s), rel=1e-15)
    assert box["peak_excursion"][1] > 0.2 > box["peak_excursion"][0] and box["exceeded"]
    command_s = run.F_s + run.F_pas_s
    force = slave["max_force"]
    assert force["limit"] == [8.0, 8.0, 8.0]
    assert force["peak_command"][1] == pytest.approx(0.8 * _peak(command_s), rel=1e-15)
    assert force["saturated_fraction"] == pytest.approx(np.mean(0.8 * np.abs(command_s) > 8.0))
    assert force["exceeded"] == (0.8 * _peak(command_s) > 8.0)


def test_wall_history_hand_values():
    sc = load_scenario(_walls_file(), [])
    sphere, box = (wall_row(w) for w in sc.environment.walls)
    d, n, F = np.empty(1), np.empty((1, 3)), np.empty(1)
    # sphere: centre (0.2, 0, 0), radius 0.05, 1000 N/m, 10 Ns/m; slave 3 cm off its centre
    # along y, moving in at 0.1 m/s: d = 0.02 m, n = +y, F_n = 1000 * 0.02 + 10 * 0.1 = 21 N
    wall_history(sphere, np.array([0.0]), np.array([1000.0]), 1000.0,
                 np.array([[0.2, 0.03, 0.0]]), np.array([[0.0, -0.1, 0.0]]), d, n, F)
    assert d[0] == pytest.approx(0.02) and n[0].tolist() == [0.0, 1.0, 0.0]
    assert F[0] == pytest.approx(21.0)
    # box: centre (0, 0.5, 0), half extents (0.1, 0.2, 0.3); 1 cm below its +x face, at rest
    wall_history(box, np.array([0.0]), np.array([500.0]), 1000.0,
                 np.array([[0.09, 0.5, 0.0]]), np.zeros((1, 3)), d, n, F)
    assert d[0] == pytest.approx(0.01) and n[0].tolist() == [1.0, 0.0, 0.0]
    assert F[0] == pytest.approx(5.0)


def _walls_file() -> str:
    """A dof = 3 paper scenario with a sphere on the slave's path and a box off it."""
    return str(Path(__file__).with_name("walls_nd.toml"))


def test_paper_wall_presses_are_the_1dof_presses(run):
    e = embed(run, (1.0, 0.0, 0.0))
    trace = next(t for t in wall_traces(e.scenario, e.series) if t.key == "environment")
    assert np.array_equal(trace.row, paper_wall_row(e.scenario.environment, 3))
    x_d = trajectory(e.scenario.human.setpoint, e.t, 3)[0]
    mine = wall_presses(e.scenario, e.series, trace, x_d, len(e.t))
    out = np.stack([run.series[name] for name in SIGNALS])
    _, theirs = run_summary(run.scenario, out, out.shape[1], run.tdpc.preset)
    assert len(mine) == len(theirs) > 0
    assert np.array_equal(mine, theirs, equal_nan=True)


def test_further_walls_per_contact(run):
    sc = load_scenario(_walls_file(), [])
    e = embed(run, (1.0, 0.0, 0.0), scenario=sc)
    sphere, box = e.metrics["walls"]
    assert (sphere["key"], sphere["type"], box["type"]) == ("environment.walls.0", "sphere", "box")
    # the slave (x from 0.3 down to -0.2 m) passes through the sphere at x = 0.2 +- 0.05 m
    # several times: its deepest point is the radius less its closest approach to the centre
    closest = float(np.abs(run.q_s - 0.2).min())
    assert sphere["max_penetration"] == pytest.approx(0.05 - closest, rel=1e-12)
    assert sphere["press_count"] >= 2 and len(sphere["presses"]) == sphere["press_count"]
    # the box lies at y = 0.5 m, never reached
    assert box["press_count"] == 0 and box["verdict"] == "no-contact" and box["peak_force"] == 0


def test_a_rotating_position_scale_along_the_normal():
    from telepass.metrics.normal import normal_scales, setpoint_along_normal

    # P = 0.75 R(90 deg) maps the master's x onto the slave's y; wall normal y: mu_n =
    # |P^T n| = 0.75, lam_n = lam = 0.5, and n . (P x_d) / mu_n is the sine along x itself
    sc = load_scenario("paper", ["dof=2", "environment.wall_normal=[0.0, 1.0]",
                                 "controller.position_scale=[[0.0, -0.75], [0.75, 0.0]]"])
    assert normal_scales(sc) == (0.75, 0.5)
    along = setpoint_along_normal(sc, 1001)
    x_d = trajectory(sc.human.setpoint, np.arange(1001) / 1000.0, 2)[0][:, 0]
    assert np.allclose(along, x_d, rtol=0, atol=1e-15) and abs(along).max() > 0.3


def test_press_gap_of_per_axis_gains_and_masses():
    """`default_press_gap` on dof > 1 takes the slowest slave loop (review: per-axis kp, mass
    and a rotated position scale crashed the metrics). Hand values: GAP_PERIODS 2 pi
    sqrt(M / K) with K the least axis stiffness 3000 N/m, M the largest mass 0.7 kg."""
    import math

    from telepass.config.loading import load_scenario
    from telepass.metrics.contact import GAP_PERIODS, default_press_gap

    one = load_scenario("paper")
    assert default_press_gap(load_scenario("paper", ["dof=3"])) == default_press_gap(one)
    sc = load_scenario("paper", ["dof=2", "controller.kp=[4000.0, 3000.0]",
                                 "slave.mass=[0.61, 0.7]"])
    assert math.isclose(default_press_gap(sc),
                        GAP_PERIODS * 2.0 * math.pi * math.sqrt(0.7 / 3000.0), rel_tol=1e-12)
    turned = load_scenario("paper", ["dof=2",
                                     "controller.position_scale=[[0.6495,-0.375],[0.375,0.6495]]"])
    assert default_press_gap(turned) > 0.0


def test_damper_energy_is_the_work_on_the_vectors():
    """On a run tilted off the axes the damper's work is F_pas . dq_m summed, not the
    product of the components along the normal (hand check: the same sum from the rows)."""
    import numpy as np

    import telepass

    sc = telepass.load_scenario("paper", {"dof": 2, "duration": 6.0,
                                          "environment.wall_normal": [0.6, 0.8],
                                          "human.setpoint.direction": [0.8, -0.6]})
    r = telepass.simulate(sc, tdpc="standard")
    F = np.stack([r.series["F_pas_x"], r.series["F_pas_y"]], axis=1)
    q = np.stack([r.series["q_m_x"], r.series["q_m_y"]], axis=1)
    by_hand = -sum(float(F[k] @ (q[k + 1] - q[k])) for k in range(len(q) - 1))
    assert r.metrics["damper_energy"] > 0.0
    assert abs(r.metrics["damper_energy"] - by_hand) <= 1e-12 * abs(by_hand)
    along = -float(np.sum(r.series["F_pas"][:-1] * np.diff(r.series["q_m"])))
    assert abs(along - by_hand) > 0.1 * abs(by_hand)  # the normal rows alone miss most of it
