"""FD per axis: an n-DOF chain decoupled along the wall's normal is the 1-DOF chain there;
a device that couples the normal with another axis is refused, naming what couples."""

import numpy as np
import pytest
from typer.testing import CliRunner

import telepass
from telepass.analysis import axes
from telepass.analysis.axes import along_normal, tangent_basis
from telepass.analysis.reports import DesignReport
from telepass.cli.main import app


def _answer(overrides):
    return DesignReport.of(telepass.load_scenario("paper", overrides)).to_dict()


def test_three_isotropic_axes_answer_as_the_paper():
    one, three = _answer({}), _answer({"dof": 3})
    assert "axes" not in one  # 1-DOF answers as before
    assert three.pop("axes") == {
        "dof": 3, "normal": [1.0, 0.0, 0.0],
        "along_normal": {"master.mass": 0.64, "master.damping": 3.4, "slave.mass": 0.61,
                         "slave.damping": 11.0},
        "controller_axis": "x", "tangential": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "tangential_environment": "free space"}
    assert three == one


def test_per_axis_devices_answer_with_their_values_along_the_normal():
    # the normal is x: the devices' x values are the paper's, the others do not enter
    per_axis = _answer({"dof": 3, "master.mass": [0.64, 1.0, 2.0], "slave.damping": [11.0, 3, 4],
                        "master.initial_position": [0.0, 0.1, 0.2]})
    per_axis.pop("axes")
    assert per_axis == _answer({})


def test_a_tilted_normal_with_isotropic_devices(monkeypatch):
    # environment.wall_normal comes with the walls geometry; until then the accessor is set
    monkeypatch.setattr(axes, "wall_normal", lambda sc: np.array([0.6, 0.8, 0.0]))
    sc = telepass.load_scenario("paper", {"dof": 3, "slave.mass": [0.61, 0.61, 5.0]})
    reduced, answer = along_normal(sc)
    # n^T M n = 0.61 (0.36 + 0.64) = 0.61: the slave's third axis is not along the normal
    assert answer["along_normal"]["slave.mass"] == pytest.approx(0.61, rel=1e-15)
    assert reduced.slave.mass == pytest.approx(0.61, rel=1e-15) and reduced.dof == 1
    assert np.allclose(answer["tangential"], [[0.0, 0.0, 1.0], [0.8, -0.6, 0.0]])


def test_a_tilted_normal_on_per_axis_masses_is_refused(monkeypatch):
    monkeypatch.setattr(axes, "wall_normal", lambda sc: np.array([0.6, 0.8, 0.0]))
    sc = telepass.load_scenario("paper", {"dof": 3, "master.mass": [1.0, 2.0, 3.0]})
    # M n = (0.6, 1.6, 0), n^T M n = 0.36 + 1.28 = 1.64, M n - 1.64 n = (-0.384, 0.288, 0)
    with pytest.raises(telepass.ScenarioError, match=(
            r"^scenario 'paper': master\.mass: couples the wall's normal \[0\.6, 0\.8, 0\] "
            r"with axis x \(mass times the normal has -0\.384 across it\): the FD criteria are "
            r"1-DOF along the normal in this version, a multi-DOF criterion \(Li, Tavakoli, "
            r"Huang 2014\) is not implemented$")):
        along_normal(sc)


def test_a_coupled_inertia_is_refused_and_a_diagonal_one_is_not():
    inertia = [[0.64, 0.0, 0.0], [0.0, 1.0, 0.2], [0.0, 0.2, 1.0]]  # y-z coupled, x apart
    sc = telepass.load_scenario("paper", {"dof": 3, "master.mass": None, "master.inertia": inertia})
    assert along_normal(sc)[1]["along_normal"]["master.mass"] == 0.64
    inertia[0][1] = inertia[1][0] = 0.1
    sc = telepass.load_scenario("paper", {"dof": 3, "master.mass": None, "master.inertia": inertia})
    with pytest.raises(telepass.ScenarioError, match=r"master\.inertia: couples the wall's normal "
                       r"\[1, 0, 0\] with axis y \(inertia times the normal has 0\.1 across"):
        along_normal(sc)


def test_tangent_basis_is_orthonormal_and_normal():
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    t = tangent_basis(n)
    assert np.allclose(t @ t.T, np.eye(2)) and np.allclose(t @ n, 0.0)


def test_design_command_says_which_direction(tmp_path):
    res = CliRunner().invoke(app, ["design", "paper", "--set", "dof=2", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "2 DOF: the answer is along the wall's normal [1, 0]; free space along the other " \
           "axis" in res.output
    assert (tmp_path / "design-bound.png").stat().st_size > 0


def test_two_port_of_a_three_dof_chain_is_the_one_along_the_normal():
    one = telepass.two_port("paper", frequencies=[1.0, 10.0])
    three = telepass.two_port("paper", frequencies=[1.0, 10.0],
                              overrides={"dof": 3, "slave.mass": [0.61, 2.0, 3.0]})
    assert np.array_equal(one.h, three.h)
