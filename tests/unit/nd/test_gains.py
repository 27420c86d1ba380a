"""The n-DOF gain matrix: per-axis gains, a matrix position scale (a frame map), user gain
matrices of 2 dof x 6 dof, what couples, eq. (15)'s weight, and the refusals."""

import numpy as np
import pytest
from typer.testing import CliRunner

import telepass
from telepass.cli.main import app
from telepass.config.loading import load_scenario
from telepass.controllers.gains import gain_matrix
from telepass.controllers.gains_nd import (
    block,
    couples,
    energy_scale,
    gain_matrix_nd,
    polar,
    sensitivity_nd,
)

ROT90 = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # +90 degrees about z


def _kron(sc):
    """The first version of gain_matrix_nd (commit 835e011): the 1-DOF matrix on each axis."""
    out = np.zeros((6, 18))
    for i in range(sc.dof):
        out[i::3, i::3] = gain_matrix(sc.controller)
    return out


@pytest.mark.parametrize("kind", ["position-force", "position-position",
                                  "position-position-reflected", "four-channel"])
def test_numbers_give_the_kron_form_bit_for_bit(kind):
    sc = load_scenario("paper", ["dof=3", f"controller.type={kind!r}"])
    assert (gain_matrix_nd(sc) == _kron(sc)).all()


def test_per_axis_gains_by_hand():
    sc = load_scenario("paper", ["dof=3", "controller.kp=[1000, 2000, 3000]",
                                 "controller.kv=[10, 20, 30]",
                                 "controller.position_scale=[1, 2, 4]",
                                 "controller.force_scale=[0.5, 1.0, 2.0]"])
    G = gain_matrix_nd(sc)
    # eq. (2) per axis: slave q_m = kp_i mu_i, q_s = -kp_i, v_s = -kv_i; master F_e = lam_i
    assert (np.diag(block(G, 1, "q_m")) == [1000.0, 4000.0, 12000.0]).all()
    assert (np.diag(block(G, 1, "q_s")) == [-1000.0, -2000.0, -3000.0]).all()
    assert (np.diag(block(G, 1, "v_s")) == [-10.0, -20.0, -30.0]).all()
    assert (np.diag(block(G, 0, "F_e")) == [0.5, 1.0, 2.0]).all()
    assert couples(sc) is None
    # S = G_s,qm T + G_s,vm at 1 kHz: kp_i mu_i * 1 ms
    assert np.allclose(np.diag(sensitivity_nd(sc)), [1.0, 4.0, 12.0], rtol=1e-15)
    # lam_i / mu_i = 0.5 on every axis: one weight for eq. (15)
    assert energy_scale(sc) == 0.5


def test_each_axis_is_its_own_1dof_controller_bit_for_bit():
    # four-channel: cm = lam mu Cs has a product of three, rounded as the 1-DOF build does
    sc = load_scenario("paper", ["dof=2", "controller.type='four-channel'",
                                 "controller.kp=[4000, 3333.3]",
                                 "controller.position_scale=[0.75, 0.3]"])
    G = gain_matrix_nd(sc)
    for i, (kp, mu) in enumerate([(4000.0, 0.75), (3333.3, 0.3)]):
        one = load_scenario("paper", ["controller.type='four-channel'", f"controller.kp={kp}",
                                      f"controller.position_scale={mu}"])
        assert (G[i::3, i::3] == gain_matrix(one.controller)).all()


def test_a_90_degree_rotation_times_2_by_hand():
    P = (2.0 * np.array(ROT90)).tolist()
    sc = load_scenario("paper", ["dof=3", f"controller.position_scale={P}"])
    G = gain_matrix_nd(sc)
    # F_s = Kp (P q_m - q_s) - Kv v_s with Kp = 4000: P q_m = (-2 q_m,y, 2 q_m,x, 2 q_m,z)
    assert np.allclose(block(G, 1, "q_m"), [[0, -8000, 0], [8000, 0, 0], [0, 0, 8000]],
                       atol=1e-9)
    assert (block(G, 1, "q_s") == -4000.0 * np.eye(3)).all()
    # F_m = lam R^T F_e, lam = 0.5: F_m,x = 0.5 F_e,y, F_m,y = -0.5 F_e,x
    assert np.allclose(block(G, 0, "F_e"), [[0, 0.5, 0], [-0.5, 0, 0], [0, 0, 0.5]], atol=1e-15)
    # eq. (15) for P = s R: w = lam / s = 0.5 / 2
    assert energy_scale(sc) == pytest.approx(0.25, rel=1e-15)
    assert couples(sc) == "controller.position_scale couples x and y"


def test_a_rotated_position_position_is_the_per_axis_one_in_the_slave_frame():
    # position-position: F_m = -lam R^T F_s, F_s = Kp (P q_m - q_s) + Kv (P v_m - v_s)
    sc = load_scenario("paper", ["dof=3", "controller.type='position-position'",
                                 f"controller.position_scale={ROT90}"])
    G = gain_matrix_nd(sc)
    R = np.array(ROT90)
    slave = G[3:6]
    assert np.allclose(G[0:3], -0.5 * R.T @ slave, atol=1e-12)
    assert np.allclose(block(G, 1, "v_m"), 80.0 * R, atol=1e-12)


def test_polar_of_a_scaled_rotation():
    R, S = polar(3.0 * np.array(ROT90))
    assert np.allclose(R, ROT90, atol=1e-15) and np.allclose(S, 3.0 * np.eye(3), atol=1e-14)


def test_a_user_matrix_on_the_axes():
    # 2 dof = 4 rows of 6 dof = 12 columns, the nd-spec order (F_m x y, F_s x y) on
    # (q_m x y, q_s x y, v_m x y, v_s x y, F_h x y, F_e x y): one coupling term, F_s,y on q_m,x
    rows = [[0.0] * 12 for _ in range(4)]
    rows[0][10], rows[1][11] = 0.5, 0.5  # F_m = 0.5 F_e
    rows[2][0], rows[3][1], rows[3][0] = 3000.0, 3000.0, 100.0
    sc = load_scenario("paper", ["dof=2", "controller.type='gain-matrix'",
                                 f"controller.gains={rows}"])
    G = gain_matrix_nd(sc)
    assert block(G, 0, "F_e")[1, 1] == 0.5 and block(G, 1, "q_m")[1, 0] == 100.0
    assert not G[2::3].any() and not G[:, 2::3].any()
    assert couples(sc) == "controller.gains couples x and y (F_s y on q_m x)"


def test_per_axis_scales_with_one_force_scale_have_no_single_weight():
    sc = load_scenario("paper", ["dof=2", "controller.position_scale=[1, 2]"])
    with pytest.raises(telepass.ScenarioError, match=r"^scenario 'paper': controller\."
                       r"position_scale: eq\. \(15\)'s weight lam/mu differs between the axes "
                       r"\(0\.5, 0\.25\)"):
        energy_scale(sc)


def test_state_space_is_1dof_only():
    sc = load_scenario("paper", ["controller.type='state-space'", "controller.A=[[0.5]]",
                                 "controller.B=[[0, 0, 0, 0, 0, 0]]",
                                 "controller.C=[[0], [0]]",
                                 "controller.D=[[0, 0, 0, 0, 0, 0.5], [3000, -4000, 0, -80, 0, 0]]",
                                 "dof=2"])
    with pytest.raises(telepass.ScenarioError, match=r"controller\.type: 'state-space' runs "
                       r"1-DOF only"):
        gain_matrix_nd(sc)


@pytest.mark.parametrize(("overrides", "message"), [
    (["dof=2", "controller.kp=[1, 2, 3]"],
     "controller.kp: 3 numbers for dof = 2 (give one per axis, or one number for every axis)"),
    (["controller.position_scale=[[1.0]]"],
     "controller.position_scale: a matrix needs dof = 2 or 3 (with dof = 1 give a number)"),
    (["dof=2", "controller.position_scale=[[1, 1], [1, 1]]"],
     "controller.position_scale: the matrix is singular"),
    (["dof=3", "controller.position_scale=[[1, 0], [0, 1]]"],
     "controller.position_scale: a 3 x 3 matrix for dof = 3"),
    (["dof=2", "controller.type='gain-matrix'", f"controller.gains={[[0.0] * 18] * 6}"],
     "controller.gains: 6 rows for dof = 2"),
])
def test_bad_forms_are_one_line_with_exit_2(overrides, message, tmp_path):
    with pytest.raises(telepass.ScenarioError, match="^--set: " + message.replace("(", r"\(")
                       .replace(")", r"\)").replace("[", r"\[")):
        load_scenario("paper", overrides)
    sets = [arg for o in overrides for arg in ("--set", o)]
    res = CliRunner().invoke(app, ["design", "paper", *sets, "--out", str(tmp_path)])
    assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output


def test_a_list_of_one_at_dof_1_is_its_number():
    sc = load_scenario("paper", ["controller.kp=[4000]"])
    assert sc.controller.kp == 4000.0 and sc == load_scenario("paper")


def test_scales_along_the_normal_by_hand():
    from telepass.controllers.per_axis import scales_along

    P = (2.0 * np.array(ROT90)).tolist()
    c = load_scenario("paper", ["dof=3", f"controller.position_scale={P}"]).controller
    # P = 2 R: |P^T n| = 2 for any unit n; lam a number: itself
    assert scales_along(c, 3, [0.6, 0.8, 0.0]) == pytest.approx((2.0, 0.5), rel=1e-15)
    c = load_scenario("paper", ["dof=2", "controller.position_scale=[0.75, 3]",
                                "controller.force_scale=[0.5, 2]"]).controller
    assert scales_along(c, 2, [0.0, 1.0]) == (3.0, 2.0)
    # n = (0.6, 0.8): |(0.45, 2.4)| = sqrt(0.2025 + 5.76), |(0.3, 1.6)| = sqrt(0.09 + 2.56)
    assert scales_along(c, 2, [0.6, 0.8]) == pytest.approx((5.9625 ** 0.5, 2.65 ** 0.5),
                                                           rel=1e-15)
    assert scales_along(load_scenario("paper").controller, 1, [1.0]) == (0.75, 0.5)


def test_lam_scales_every_master_row_of_an_n_dof_gain_matrix():
    from telepass.controllers.gains import scaled_controller

    rows = [[float(r * 12 + j) for j in range(12)] for r in range(4)]
    sc = load_scenario("paper", ["dof=2", "controller.type='gain-matrix'",
                                 f"controller.gains={rows}"])
    scaled = scaled_controller(sc.controller, 0.25).gains  # lam 0.5 -> 0.25: ratio 0.5
    assert scaled[:2] == [[0.5 * g for g in row] for row in rows[:2]] and scaled[2:] == rows[2:]
