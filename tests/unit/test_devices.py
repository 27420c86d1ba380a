"""Device models and per-axis devices: what a model supplies, what wins, what 1-DOF runs do
with it (the actuator saturates, limits are reported), and the refusals."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import telepass
from telepass.cli.main import app
from telepass.config.devices import MODELS, device_axes, site_max_force
from telepass.metrics.device_limits import device_limits
from telepass.sim.sites import site_parameters


def _load(overrides):
    return telepass.load_scenario("paper", overrides)


def test_a_model_supplies_what_the_device_omits():
    sc = _load({"master.model": "omni", "master.mass": None})
    # CHAI3D CPhantomDevices.cpp:519-531 (3.3 N, 0.10 m); the Omni Device Guide's 45 g
    assert (sc.master.mass, sc.master.max_force_norm, sc.master.workspace_radius) == (
        0.045, 3.3, 0.10)
    assert MODELS["omni"].max_stiffness == 700.0 and MODELS["omni"].max_damping == 5.0
    # explicit keys win over the model's
    sc = _load({"master.model": "omni", "master.workspace_radius": 0.2})
    assert (sc.master.mass, sc.master.workspace_radius) == (0.64, 0.2)


def test_a_model_without_a_published_mass_needs_one():
    with pytest.raises(telepass.ScenarioError, match=r"^overrides: master\.mass: the 'falcon' "
                       r"model \(Novint Falcon\) has no published apparent mass; give mass"):
        _load({"master.model": "falcon", "master.mass": None})


def test_a_changed_model_brings_its_own_values():
    omni = _load({"master.model": "omni", "master.mass": None})
    # the dump holds what the scenario gave, so the Omni's 45 g is not carried to the Falcon
    assert omni.model_dump()["master"]["mass"] is None
    with pytest.raises(telepass.ScenarioError, match="master.mass: the 'falcon' model"):
        telepass.load_scenario(omni, {"master.model": "falcon"})
    falcon = telepass.load_scenario(omni, {"master.model": "falcon", "master.mass": 0.1})
    assert (falcon.master.max_force_norm, falcon.master.workspace_radius) == (8.0, 0.04)


def test_which_limit_saturates_a_site():
    sc = _load({"master.model": "touch"})
    assert (site_max_force(sc, "master"), site_max_force(sc, "slave")) == (3.3, None)
    master, slave = site_parameters(sc, telepass.config.presets.resolve(sc.tdpc, None))
    assert (master.max_force, slave.max_force) == (3.3, float("inf"))
    # an explicit actuators.max_force wins over the model's; the device's own over both
    sc = _load({"master.model": "touch", "actuators.max_force": 10.0})
    assert (site_max_force(sc, "master"), site_max_force(sc, "slave")) == (10.0, 10.0)
    sc = _load({"master.max_force": 2.0, "actuators.max_force": 10.0})
    assert (site_max_force(sc, "master"), site_max_force(sc, "slave")) == (2.0, 10.0)


def test_one_dof_lists_and_a_one_by_one_inertia_are_the_numbers():
    sc = _load({"master.mass": [0.64], "slave.damping": [11.0], "dof": 1})
    assert sc == _load({})
    sc = _load({"master.mass": None, "master.inertia": [[0.64]]})
    assert sc.master.mass == 0.64 and sc.master.inertia is None


def test_per_axis_devices_resolve_onto_their_axes():
    sc = _load({"dof": 3, "slave.mass": [1.0, 2.0, 3.0], "slave.max_force": 5.0,
                "master.mass": None, "master.inertia": [[1, 0.1, 0], [0.1, 1, 0], [0, 0, 2]]})
    slave, master = device_axes(sc, "slave"), device_axes(sc, "master")
    assert np.array_equal(slave.inertia, np.diag([1.0, 2.0, 3.0]))
    assert slave.max_force.tolist() == [5.0, 5.0, 5.0]
    assert master.damping.tolist() == [3.4, 3.4, 3.4] and master.inertia[0, 1] == 0.1


@pytest.mark.parametrize(("overrides", "message"), [
    ({"dof": 3, "master.mass": [1.0, 2.0]},
     "master.mass: 2 numbers for dof = 3 (give one per axis"),
    ({"dof": 2, "master.mass": None, "master.inertia": [[1.0, 0.5], [0.4, 1.0]]},
     "master.inertia: is not symmetric (row 0 column 1 is 0.5, row 1 column 0 is 0.4)"),
    ({"dof": 2, "master.mass": None, "master.inertia": [[1.0, 2.0], [2.0, 1.0]]},
     "master.inertia: is not positive definite (smallest eigenvalue -1 kg)"),
    ({"dof": 2, "master.mass": None, "master.inertia": [[1.0, 0.0]]},
     "master.inertia: must be a square matrix"),
    ({"dof": 3, "master.mass": None, "master.inertia": [[1.0, 0.0], [0.0, 1.0]]},
     "master.inertia: a 2 x 2 matrix for dof = 3"),
    ({"master.inertia": [[1.0]]}, "master.inertia: give mass (per axis) or inertia"),
    ({"master.mass": None, "master.inertia": [[1e-320]]},
     "master.inertia: is too small to compute with (eigenvalues 1e-320 to 1e-320 kg)"),
    ({"master.max_force": 1.0, "master.max_force_norm": 2.0},
     "master.max_force_norm: give max_force (per axis) or max_force_norm, not both"),
    ({"dof": 2, "slave.workspace_box": [0.1]}, "slave.workspace_box: 1 numbers for dof = 2"),
    ({"master.model": "phantom"}, "master.model: Input should be 'touch', 'omni'"),
    ({"dof": 4}, "dof: Input should be 1, 2 or 3"),
])
def test_bad_devices_are_refused_in_one_line(overrides, message):
    with pytest.raises(telepass.ScenarioError) as info:
        _load(overrides)
    assert str(info.value).startswith(f"overrides: {message}"), str(info.value)


@pytest.fixture(scope="module")
def touch_runs():
    """The paper to the stiff wall (9 s) with a Touch master, with and without its limit."""
    limited = telepass.simulate(_load({"duration": 9.0, "master.model": "touch"}), "none")
    free = telepass.simulate(_load({"duration": 9.0}), "none")
    return limited, free


def test_a_touch_master_saturates_at_its_force(touch_runs):
    limited, free = touch_runs
    # the held master force from the plant's work: W_m grows by F_held dq over each period
    dW, dq = np.diff(limited.W_m), np.diff(limited.q_m)
    moving = np.abs(dq) > 1e-6
    held = dW[moving] / dq[moving]
    assert np.abs(held).max() <= 3.3 * (1 + 1e-6)
    assert np.abs(free.F_m + free.F_pas).max() > 3.3  # unlimited, it would push harder
    assert not np.array_equal(limited.q_m, free.q_m)


def test_the_run_reports_the_limits_it_exceeded(touch_runs):
    limited, free = touch_runs
    report = device_limits(limited.scenario, limited.series)
    assert set(report) == {"master"}  # the slave states no limit
    force, room = report["master"]["max_force"], report["master"]["workspace"]
    command = np.abs(limited.F_m + limited.F_pas)
    assert force["limit"] == 3.3 and force["peak_command"] == command.max()
    assert force["exceeded"] and 0 < force["saturated_fraction"] == np.mean(command > 3.3)
    # the paper's operator pulls the master ~0.4 m: beyond the Touch's 0.075 m workspace
    assert room == {"limit": 0.075, "peak_excursion": np.abs(limited.q_m).max(),
                    "exceeded": True}
    assert device_limits(free.scenario, free.series) is None


def test_the_time_domain_commands_refuse_more_than_one_dof(tmp_path):
    # `run`, `telepass.simulate` and `loopback` run dof > 1 (`telepass.sim.nd`,
    # tests/unit/nd/test_realtime_loopback.py; `site` refuses it there); these do not yet
    runner = CliRunner()
    for command in (["sweep", "--grid", "controller.kp=1,2"], ["complementarity"],
                    ["identify"]):
        res = runner.invoke(app, [command[0], "paper", *command[1:], "--set", "dof=2",
                                  "--out", str(tmp_path / command[0])])
        assert res.exit_code == 2, (command, res.output)
        assert "dof: 2 axes: this command runs 1-DOF scenarios" in res.output
        assert len(res.output.strip().splitlines()) == 1 and "Traceback" not in res.output
        assert not (tmp_path / command[0]).exists()


def test_metrics_json_carries_device_limits(tmp_path):
    res = CliRunner().invoke(app, ["run", "paper", "--tdpc", "none", "--set", "duration=2.0",
                                   "--set", "slave.model=omega3", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    run = json.loads((tmp_path / "metrics.json").read_text())["runs"]["none"]
    slave = run["device_limits"]["slave"]
    assert slave["model"] == "omega3" and slave["max_force"]["limit"] == 12.0
    assert slave["max_force"]["actuator_limit"] == 12.0 and "master" not in run["device_limits"]


def test_a_sweep_over_dof_is_refused_before_any_run(tmp_path):
    res = CliRunner().invoke(app, ["sweep", "paper", "--grid", "dof=1,2", "--out",
                                   str(tmp_path / "s")])
    assert res.exit_code == 2
    assert res.output.strip() == ("telepass: error: --grid: dof: 2 axes: this command runs "
                                  "1-DOF scenarios in this version; telepass run, loopback and "
                                  "design take dof > 1")
    assert not (tmp_path / "s").exists()


def test_excite_stays_below_the_models_force():
    from telepass.realtime.excite import Excitation, excite

    sc = _load({"master.model": "touch"})
    with pytest.raises(telepass.ScenarioError,
                       match=r"^--amplitude: 4 N is above the actuator limit 3\.3 N"):
        excite(sc, "master", excitation=Excitation(amplitude=4.0))
    with pytest.raises(telepass.ScenarioError, match="dof: 2 axes"):
        excite(_load({"dof": 2}), "master")


def test_each_site_reads_its_own_encoder():
    sc = _load({"master.position_resolution": 1e-4, "sensors.position_resolution": 2e-5})
    master, slave = site_parameters(sc, telepass.config.presets.resolve(sc.tdpc, None))
    assert (master.resolution, slave.resolution) == (1e-4, 2e-5)
    # eq. (2) on what the encoders read: the master in steps of 1 mm, the slave exactly
    # (kp 4000 N/m, kv 80 Ns/m, mu 0.75; the slave velocity a backward difference at 1 kHz)
    run = telepass.simulate(_load({"duration": 0.5, "master.position_resolution": 1e-3}), "none")
    q_m = 1e-3 * np.round(run.q_m / 1e-3)
    expected = 4000.0 * (0.75 * q_m[1:] - run.q_s[1:]) - 80.0 * np.diff(run.q_s) * 1000.0
    assert run.F_s[1:] == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert np.abs(q_m - run.q_m).max() > 1e-4  # the quantisation shows
