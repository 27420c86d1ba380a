"""The n-DOF oracle (`tests.oracle_nd`) against the 1-DOF oracle, a rotation and the walls' energy.

The 1-DOF oracle is itself checked against the compiled 1-DOF kernel (test_kernel_properties),
so a dof = 3 run moving along x that gives its rows checks the n-DOF oracle's per-axis
arithmetic; the rotated run checks its vector forms (norms, dots, the cut along F's own
direction); the walls' work against their springs' energy checks the contact forces.
"""

import math

import numpy as np
import pytest
from tests.oracle import SIGNALS, simulate_slowly
from tests.oracle_nd import fit_vec, simulate_slowly_nd

import telepass
from telepass.config.schema import PRESET_NAMES
from telepass.sim.signals_nd import PER_AXIS_ENERGY, VECTOR

# A short press into the wall (as test_kernel_properties' PRESS), 0.25 s.
PRESS = {"duration": 0.25, "human.stiffness": 400.0, "human.damping": 10.0,
         "human.setpoint": {"type": "constant", "position": -0.1},
         "environment.wall_position": -0.01, "environment.segments.1.start": 0.1}
DELAY = {"channel.forward.delay": 0.01, "channel.backward.delay": 0.02}
# (no force bias: nd-spec puts it on every axis, where it pushes y and z)
HARDWARE = {"sensors.position_resolution": 1e-5, "actuators.max_force": 40.0,
            "tdpc.damper_location": "both"}
ENERGIES = ("total", "per-axis")


def _press(extra=None, **more):
    return telepass.load_scenario("paper", {**PRESS, **DELAY, **(extra or {}), **more})


@pytest.mark.parametrize("preset", PRESET_NAMES)
@pytest.mark.parametrize("dof", [2, 3])
@pytest.mark.parametrize("hardware", [{}, HARDWARE], ids=["ideal", "hardware"])
def test_moving_along_x_gives_the_1dof_oracle_on_x(preset, dof, hardware):
    """x rows = the 1-DOF oracle's to 1e-12 (nd-spec equivalence 2; observed bit for bit),
    the other axes exactly 0, under both energies; per-axis energy's x rows are the 1-DOF
    energies and its other axes' observers stay idle (the tanks at their H_d)."""
    one = simulate_slowly(_press(hardware), preset)
    for energy in ENERGIES:
        nd = simulate_slowly_nd(_press(hardware, dof=dof), preset, energy)
        assert len(nd["q_m"]) == len(one["q_m"]) == 251
        rows = [(s, s) for s in SIGNALS if not (energy == "per-axis" and s in PER_AXIS_ENERGY)]
        rows += [(s + "_x", s) for s in VECTOR]
        if energy == "per-axis":
            rows += [(s + "_x", s) for s in PER_AXIS_ENERGY]
        for mine, theirs in rows:
            np.testing.assert_allclose(nd[mine], one[theirs], rtol=0, atol=1e-12,
                                       err_msg=f"{energy} {mine}")
        for s in VECTOR:
            for axis in "yz"[:dof - 1]:
                assert not np.any(nd[f"{s}_{axis}"]), f"{energy} {s}_{axis}"
        if energy == "per-axis":
            H_d = _press(hardware).tdpc.tank_levels[0] if preset == "two-layer" else 0.0
            for s in ("E_in_m", "E_out_s", "unpaid_m", "H"):
                assert not np.any(nd[f"{s}_y"]), s
            assert np.all(np.array(nd["tank_m_y"]) == H_d)


def _rotation() -> np.ndarray:
    """30 degrees about z, then 20 degrees about y: a normal off every axis."""
    a, b = math.radians(30.0), math.radians(20.0)
    Rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    return Ry @ Rz


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_a_rotated_press_rotates_the_rows_and_keeps_the_energies(preset):
    """The press along the tilted normal n = R e_x (wall and set-point), isotropic devices:
    vectors are n times the 1-DOF oracle's values, and energies equal its, under total
    (nd-spec equivalence 3: 1e-9 of each signal's scale, at least 1 mm, mN, mJ).

    `delayed` is held to 1e-6 (measured: 6.6e-7 on F_pas_s, 2e-7 on margin_m): its cut is
    sqrt-sensitive where the slave rests on a zero margin (b = sigma = 0: the force allowed
    is sqrt(margin / (T a))), and the rotated sums leave a margin of 4e-19 J where the 1-DOF
    run has 0, which allows 5e-7 N at sample 12 of this press; `delayed-extended`'s credit
    keeps the margin off zero (measured 3e-12)."""
    n = _rotation()[:, 0]
    tilted = {"dof": 3, "environment.wall_normal": n.tolist(),
              "human.setpoint": {"type": "constant", "position": -0.1,
                                 "direction": n.tolist()}}
    relative = 1e-6 if preset == "delayed" else 1e-9
    one = simulate_slowly(_press(), preset)
    nd = simulate_slowly_nd(_press(tilted), preset, "total")
    assert len(nd["q_m"]) == len(one["q_m"])
    for s in SIGNALS:
        scale = max(1e-3, float(np.max(np.abs(one[s]), initial=0.0)))
        np.testing.assert_allclose(nd[s], one[s], rtol=0, atol=relative * scale, err_msg=s)
        if s in VECTOR:
            got = np.column_stack([nd[f"{s}_{a}"] for a in "xyz"])
            np.testing.assert_allclose(got, np.outer(one[s], n), rtol=0,
                                       atol=relative * scale, err_msg=s)


def _corner(coulomb: float, viscous: float) -> dict:
    """The paper wall (normal x, at -0.01 m) and a floor of normal y at -0.01 m; the operator
    presses into both and slides along z (a Lissajous figure: z only moves)."""
    return {"dof": 3, "environment.segments": [{"start": 0.0, "stiffness": 2000.0}],
            "environment.walls": [{"type": "plane", "normal": [0.0, 1.0, 0.0], "offset": -0.01,
                                   "stiffness": 3000.0, "friction_coulomb": coulomb,
                                   "friction_viscous": viscous, "friction_velocity": 0.01}],
            "human.setpoint": {"type": "lissajous", "centre": [-0.05, -0.05, 0.0],
                               "amplitude": [0.0, 0.0, 0.05], "frequency": [1.0, 1.0, 2.0]},
            "duration": 0.5}


def _spring_energy(run) -> np.ndarray:
    """1/2 K d^2 of both walls at the slave's positions (hand formula of the README)."""
    d_x = np.maximum(-0.01 - np.array(run["q_s_x"]), 0.0)
    d_y = np.maximum(-0.01 - np.array(run["q_s_y"]), 0.0)
    return 0.5 * 2000.0 * d_x ** 2 + 0.5 * 3000.0 * d_y ** 2


def test_a_frictionless_corner_gives_back_its_springs_energy():
    """No friction, no wall damping: what the walls did on the slave is minus their springs'
    energy (-W_e = 1/2 K d^2 summed; 1.07 J at most, measured 7e-7 J apart at the end: the RK4
    error, asserted to 1e-4 of the largest)."""
    run = simulate_slowly_nd(_press(_corner(0.0, 0.0)), "none", "total")
    spring = _spring_energy(run)
    assert spring.max() > 0.01  # J: pressed into both walls
    assert min(run["q_s_x"]) < -0.01 and min(run["q_s_y"]) < -0.01
    np.testing.assert_allclose(-np.array(run["W_e"]), spring, rtol=0, atol=1e-4 * spring.max())


def test_friction_in_the_corner_only_dissipates():
    """With Coulomb and viscous friction the walls take more than their springs hold
    (-W_e - 1/2 K d^2: 1.5 J over the 0.5 s of sliding at up to 0.4 m/s, measured; at least
    0.1 J asserted), and what they took never comes back beyond the RK4 error of the
    frictionless run (2.7e-6 J per sample, measured; 1e-5 J asserted)."""
    run = simulate_slowly_nd(_press(_corner(0.5, 2.0)), "none", "total")
    lost = -np.array(run["W_e"]) - _spring_energy(run)
    assert lost[-1] > 0.1
    assert np.diff(lost).min() > -1e-5


def _diagonal(dof: int) -> dict:
    """A sine along the diagonal (0.6, 0.8) into the paper wall tilted to (0.8, 0.6) and a
    floor of normal y with friction: every axis of the plane works."""
    pad = [0.0] * (dof - 2)
    return {"dof": dof, "duration": 0.3, "environment.wall_normal": [0.8, 0.6, *pad],
            "environment.walls": [{"type": "plane", "normal": [0.0, 1.0, *pad],
                                   "offset": -0.03, "stiffness": 1500.0,
                                   "friction_coulomb": 0.3, "friction_viscous": 1.0}],
            "human.setpoint": {"type": "sine", "amplitude": 0.1, "frequency": 1.0,
                               "direction": [0.6, 0.8, *pad]}}


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_a_dof2_run_is_the_dof3_run_with_z_at_rest(preset):
    """nd-spec: a dof = 2 run keeps z at exactly 0 and reports x, y: every row of the dof = 2
    run equals the dof = 3 run's, bit for bit (a z term adds 0), under both energies; but
    the per-axis two-layer tanks' sums, where dof = 3 has a third tank (z's, at its H_d)."""
    for energy in ENERGIES:
        two = simulate_slowly_nd(_press(_diagonal(2)), preset, energy)
        three = simulate_slowly_nd(_press(_diagonal(3)), preset, energy)
        assert max(np.abs(two["q_s_y"])) > 1e-3  # the plane's second axis moves
        for name, values in two.items():
            if energy == "per-axis" and name in ("tank_m", "tank_s"):
                # the dof = 3 sum also counts z's tank (at rest at its H_d); x's and y's
                # rows are compared bit for bit with the others
                np.testing.assert_allclose(np.array(values) + np.array(three[name + "_z"]),
                                           three[name], rtol=1e-12, atol=0.0)
                continue
            np.testing.assert_array_equal(values, three[name], err_msg=f"{energy} {name}")
        for s in VECTOR:
            assert not np.any(three[f"{s}_z"]), s


def test_per_axis_energy_is_refused_where_the_inertia_couples():
    sc = _press(dof=2, master={"inertia": [[0.64, 0.1], [0.1, 0.64]], "damping": 3.4})
    with pytest.raises(ValueError, match="tdpc.energy: per-axis, but master.inertia"):
        simulate_slowly_nd(sc, "extended", "per-axis")
    assert len(simulate_slowly_nd(sc, "extended", "total")["q_m"]) == 251


def test_the_vector_cut_scales_along_the_force():
    """A force F = (3, 4) N at v_next = (1, 0) m/s, R = 0.5 T / M I (T = 1 ms, M = 0.5 kg),
    sigma = 0, F_before = 0, margin 1 mJ: g(F) = 3 + 2 * 0.001 * 25 = 3.05 W > 1 W allowed.
    Along u = (0.6, 0.8): b_u = 0.6, a_u = 0.002: the root of 0.002 x^2 + 0.6 x - 1 is
    x = 1.6624... N (by hand: (-0.6 + sqrt(0.36 + 0.008)) / 0.004)."""
    r = 0.5e-3 / 0.5
    F = fit_vec([3.0, 4.0], [1.0, 0.0], 1e-3, 1e-3, [0.0, 0.0], [[r, 0.0], [0.0, r]], 0.0)
    x = (-0.6 + math.sqrt(0.36 + 0.008)) / 0.004
    np.testing.assert_allclose(F, [0.6 * x, 0.8 * x], rtol=1e-12)
    assert fit_vec([0.5, 0.0], [1.0, 0.0], 1e-3, 1e-3, [0.0, 0.0],
                   [[r, 0.0], [0.0, r]], 0.0) == [0.5, 0.0]  # g = 0.5005 W: kept


@pytest.mark.parametrize("controller", [
    {"controller.type": "position-force"},
    {"controller.type": "position-position", "controller.kp": [4000.0, 3000.0, 2000.0],
     "controller.position_scale": [0.75, 0.5, 1.0]},
    {"controller.type": "four-channel"},
    {"controller.type": "position-position-reflected",
     "controller.position_scale": [[0.0, -0.75, 0.0], [0.75, 0.0, 0.0], [0.0, 0.0, 0.75]]},
    {"controller.type": "position-force",
     "controller.position_scale": [[1.0, 0.2, 0.0], [0.0, 0.8, 0.0], [0.0, 0.0, 0.5]]},
], ids=["pf", "pp-per-axis", "4ch", "rotation", "sheared"])
def test_the_oracles_gain_rows_are_the_controllers_matrix(controller):
    """The oracle's rows (the 1-DOF oracle's per axis, a matrix scale through its polar form
    written here) equal `controllers.gains_nd.gain_matrix_nd`, written apart (1e-12)."""
    from tests.oracle_nd import gain_rows

    from telepass.controllers.gains_nd import gain_matrix_nd

    sc = _press(dof=3, **controller)
    mine = gain_rows(sc)
    theirs = gain_matrix_nd(sc)
    for site, p in enumerate(("m", "s")):
        for i in range(3):
            np.testing.assert_allclose(mine[p][i], theirs[site * 3 + i], rtol=0, atol=1e-12)
