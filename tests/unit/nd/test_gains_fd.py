"""FD on n axes with per-axis or coupled controllers: the answer is the normal direction's
1-DOF chain; a controller that couples axes, or gains that differ across the normal, are
refused in one line naming the key."""

import pytest
from typer.testing import CliRunner

import telepass
from telepass.analysis.axes import along_normal
from telepass.analysis.reports import DesignReport
from telepass.cli.main import app


def _answer(overrides):
    return DesignReport.of(telepass.load_scenario("paper", overrides)).to_dict()


def test_per_axis_gains_answer_with_the_normal_axis_gains():
    # normal x: the x gains are the paper's (Kp 4000, Kv 80, mu 0.75, lam 0.5), y and z are not
    three = _answer({"dof": 3, "controller.kp": [4000.0, 100.0, 9000.0],
                     "controller.kv": [80.0, 1.0, 2.0], "controller.position_scale": [0.75, 2, 3],
                     "controller.force_scale": [0.5, 0.1, 0.2]})
    assert three.pop("axes")["controller_axis"] == "x"
    assert three == _answer({})


def test_the_design_text_names_the_controller_axis(tmp_path):
    res = CliRunner().invoke(app, ["design", "paper", "--set", "dof=2", "--set",
                                   "environment.wall_normal=[0, 1]", "--set",
                                   "controller.kp=[100, 4000]", "--out", str(tmp_path)])
    assert res.exit_code == 0 and "    the controller's gains of axis y\n" in res.output


def test_along_the_y_normal_the_y_gains_are_the_1dof_controller():
    sc = telepass.load_scenario("paper", {"dof": 2, "environment.wall_normal": [0.0, 1.0],
                                          "controller.kp": [100.0, 3000.0]})
    reduced, answer = along_normal(sc)
    assert answer["controller_axis"] == "y" and reduced.controller.kp == 3000.0
    assert reduced.controller.position_scale == 0.75 and reduced.dof == 1


def test_a_diagonal_scale_matrix_is_its_entry_on_the_normal():
    sc = telepass.load_scenario("paper", {"dof": 2,
                                          "controller.position_scale": [[0.75, 0.0], [0.0, 2.0]]})
    assert along_normal(sc)[0].controller.position_scale == 0.75
    assert _answer({"dof": 2, "controller.position_scale": [[0.75, 0.0], [0.0, 2.0]]}).keys() \
        == _answer({"dof": 2}).keys()


def test_a_user_gain_matrix_diagonal_on_the_axes_is_its_normal_block():
    # the paper's G (position-force, Table I) on x and on y, as a 4 x 12 matrix
    g = [[0.0, 0, 0, 0, 0, 0.5], [3000.0, -4000.0, 0, -80.0, 0, 0]]
    rows = [[0.0] * 12 for _ in range(4)]
    for site in range(2):
        for axis in range(2):
            for j in range(6):
                rows[2 * site + axis][2 * j + axis] = g[site][j]
    nd = {"dof": 2, "controller.type": "gain-matrix", "controller.gains": rows}
    one = {"controller.type": "gain-matrix", "controller.gains": g}
    assert along_normal(telepass.load_scenario("paper", nd))[0].controller.gains == g
    got = _answer(nd)
    got.pop("axes")
    assert got == _answer(one)


@pytest.mark.parametrize(("overrides", "key", "what"), [
    ({"controller.position_scale": [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]},
     "controller.position_scale", "couples x and y"),
    ({"environment.wall_normal": [0.6, 0.8, 0.0], "controller.kp": [4000.0, 3000.0, 4000.0]},
     "controller.kp", "differs between the axes of the wall's normal [0.6, 0.8, 0] (F_s on q_m)"),
])
def test_coupling_or_differing_gains_are_refused_by_every_criterion(overrides, key, what,
                                                                      tmp_path):
    sc = telepass.load_scenario("paper", {"dof": 3, **overrides})
    with pytest.raises(telepass.ScenarioError) as err:
        along_normal(sc)
    message = str(err.value)
    assert message.startswith(f"scenario 'paper': {key}: {what}")
    assert message.endswith("a multi-DOF criterion (Li, Tavakoli, Huang 2014) is not "
                            "implemented")
    sets = [arg for k, v in {"dof": 3, **overrides}.items()
            for arg in ("--set", f"{k}={v}")]
    res = CliRunner().invoke(app, ["design", "paper", *sets, "--out", str(tmp_path)])
    assert res.exit_code == 2 and message in res.output.replace("\n", "")


def test_design_on_three_axes_is_the_paper_exactly():
    three = _answer({"dof": 3})
    three.pop("axes")
    assert three == _answer({})
