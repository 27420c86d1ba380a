"""The n-DOF plant (`telepass.sim.nd.plant`): the 1-DOF plant on x bit for bit, eq. (1) with a
coupled inertia on hand-computed values, the substeps rule, the set-point table, divergence."""

import math

import numpy as np
import pytest

import telepass
from telepass.config.loading import load_scenario
from telepass.errors import ScenarioError
from telepass.sim.nd.plant import (
    N_STATE_ND,
    X_ND,
    diverged_nd,
    initial_state_nd,
    plant_nd,
    port_forces_nd,
    rk4_period_nd,
    setpoint_table_bytes_nd,
    setpoint_table_nd,
    substeps_nd,
)
from telepass.sim.plant import N_STATE, X, _rk4_period
from telepass.sim.setpoints import setpoint_table
from telepass.sim.simulate import plant, plant_substeps

STATE_1D = ("q_m", "v_m", "q_s", "v_s")


# tests/unit/test_walls_1dof.py's slot: an upper wall at q = +0.2 (normal -1), soft then
# stiff, damped; in 3-D its normal is -x and its friction (none along x) stays 0
UPPER = {"type": "plane", "normal": [-1.0], "offset": -0.2, "damping": 5.0,
         "friction_viscous": 3.0, "friction_coulomb": 0.2,
         "segments": [{"start": 0.0, "stiffness": 1000.0}, {"start": 5.0, "stiffness": 3000.0}]}
SLOT = {"duration": 8.0, "environment.walls": [UPPER]}


def _in_3d(overrides, dof):
    walls = [{**w, "normal": w["normal"] + [0.0] * (dof - 1)}
             for w in overrides.get("environment.walls", [])]
    return {**overrides, "dof": dof, **({"environment.walls": walls} if walls else {})}


def _held_forces(overrides):
    """Master and slave forces of a 1-DOF run per period (command plus passivity controller;
    any sequence drives both plants alike, this one presses the walls as the paper does)."""
    r = telepass.simulate("paper", overrides=overrides)
    s = r.series
    return r, np.asarray(s["F_m"]) + np.asarray(s["F_pas"]), (np.asarray(s["F_s"])
                                                              + np.asarray(s["F_pas_s"]))


@pytest.mark.parametrize(("dof", "overrides"), [(3, {}), (2, {}), (3, SLOT)],
                         ids=["dof3", "dof2", "dof3-slot"])
def test_paper_length_sequence_is_the_1dof_plant_on_x_bit_for_bit(dof, overrides):
    """nd-spec "Equivalences" 2 for the plant: isotropic devices, the paper wall of normal
    +x (and the slot's upper wall of normal -x, with friction), the sine along x, forces
    along x: every period's x state == the 1-DOF `_rk4_period`'s (floats compared with ==),
    y and z exactly 0."""
    r, Fm, Fs = _held_forces(overrides)
    sc1 = r.scenario
    sc = load_scenario("paper", _in_3d(overrides, dof))
    n_sub = substeps_nd(sc)
    assert n_sub == plant_substeps(sc1)
    T, rate = 1.0 / sc.sample_rate, float(sc.sample_rate)
    p1, sp1 = plant(sc1), setpoint_table(sc1.human.setpoint, rate, sc1.n_samples, n_sub)
    p, sp = plant_nd(sc), setpoint_table_nd(sc, n_sub)
    x1, x = np.zeros(N_STATE), initial_state_nd(p)
    x_d, xdot_d = sp1[0, 0], sp1[1, 0]
    ones = np.zeros((sc.n_samples, N_STATE))
    nds = np.zeros((sc.n_samples, N_STATE_ND))
    for k in range(sc.n_samples):
        x_d, xdot_d = _rk4_period(k, T, n_sub, x1, p1, sp1, rate, x_d, xdot_d, Fm[k], Fs[k])
        rk4_period_nd(k, T, n_sub, x, p, sp, (Fm[k], 0.0, 0.0), (Fs[k], 0.0, 0.0))
        ones[k], nds[k] = x1, x
    for name in STATE_1D:
        c = getattr(X_ND, name)
        assert np.array_equal(nds[:, c], ones[:, getattr(X, name)]), name
        assert not nds[:, c + 1:c + 3].any(), name  # y, z: exactly 0
    for name in ("W_m", "W_s", "W_h", "W_e"):
        assert np.array_equal(nds[:, getattr(X_ND, name)], ones[:, getattr(X, name)]), name
    # the sequence is the paper's: the slave pressed the wall at -0.2 m, the wall did work
    assert ones[:, X.q_s].min() < sc.environment.wall_position and ones[-1, X.W_e] != 0.0
    if overrides:  # and the upper wall at +0.2 m
        assert ones[:, X.q_s].max() > 0.2


def test_plant_nd_embeds_dof_2_in_three_axes():
    """z: 1 kg, no damping, at 0; the normal padded with 0; a wall's segments in slots (inf
    past its last), a box's z half extent infinite."""
    box = {"type": "box", "centre": [0.1, 0.0], "half_extents": [0.02, 0.03], "stiffness": 9.0}
    sc = load_scenario("paper", {**_in_3d(SLOT, 2), "slave.mass": [0.5, 0.7],
                                 "environment.wall_normal": [0.6, 0.8],
                                 "environment.walls": _in_3d(SLOT, 2)["environment.walls"]
                                 + [box]})
    p = plant_nd(sc)
    assert p.slave_mass == (0.5, 0.7, 1.0) and p.slave_damping == (11.0, 11.0, 0.0)
    assert p.master_mass == (0.64, 0.64, 1.0) and not p.master_full
    assert p.wall_normal == (0.6, 0.8, 0.0) and p.q_s0 == (0.0, 0.0, 0.0)
    assert p.wall_slots == 2 and len(p.walls) == 2 * 12
    assert p.wall_starts.tolist() == [0.0, 5.0, 0.0, math.inf]
    assert p.wall_stiffnesses.tolist() == [1000.0, 3000.0, 9.0, 0.0]
    assert p.walls[12 + 9:12 + 12].tolist() == [0.02, 0.03, math.inf]
    assert type(plant_nd(load_scenario("paper", ["dof=2"]))).__name__ == "PlantND"


def test_coupled_inertia_accelerates_as_its_inverse_says():
    """M = [[2, 0.5, 0], [0.5, 1, 0], [0, 0, 1]] kg (det 1.75), no damping, no operator, 1 N
    on x from rest: a = M^-1 F = (1, -0.5, 0) / 1.75 m/s^2 by hand; a constant force is a
    quadratic motion, which RK4 integrates exactly: v = a t, q = a t^2 / 2 after t = 10 T."""
    sc = load_scenario("paper", {"dof": 3, "master.mass": None, "master.damping": 0.0,
                                 "human.stiffness": 0.0, "human.damping": 0.0,
                                 "master.inertia": [[2.0, 0.5, 0.0], [0.5, 1.0, 0.0],
                                                    [0.0, 0.0, 1.0]]})
    p = plant_nd(sc)
    assert p.master_full and not p.slave_full and p.master_mass == (2.0, 1.0, 1.0)
    x, sp, T = initial_state_nd(p), setpoint_table_nd(sc, 1), 1.0 / sc.sample_rate
    for k in range(10):
        rk4_period_nd(k, T, 1, x, p, sp, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    a, t = np.array([1.0, -0.5, 0.0]) / 1.75, 10 * T
    np.testing.assert_allclose(x[X_ND.v_m:X_ND.v_m + 3], a * t, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(x[X_ND.q_m:X_ND.q_m + 3], a * t * t / 2, rtol=1e-12, atol=1e-18)
    # the work of the actuator is the kinetic energy (no damping): 1/2 v^T M v = F_x q_x
    assert x[X_ND.W_m] == pytest.approx(x[X_ND.q_m], rel=1e-12)


def test_substeps_take_the_smallest_eigenvalue_of_an_inertia():
    """The paper's wall made 2e5 N/m: on the 0.61 kg slave sqrt(2e5 / 0.61) = 572.6 rad/s,
    572.6 / 1000 / 0.05 = 11.45 -> 12 steps (the 1-DOF count); with the slave inertia
    [[0.61, 0.3], [0.3, 0.61]] (eigenvalues 0.31 and 0.91 kg) sqrt(2e5 / 0.31) = 803.2 rad/s
    -> 16.06 -> 17."""
    stiff = {"environment.segments": [{"start": 0.0, "stiffness": 2e5}]}
    assert plant_substeps(load_scenario("paper", stiff)) == 12
    assert substeps_nd(load_scenario("paper", {**stiff, "dof": 3})) == 12
    coupled = {**stiff, "dof": 2, "slave.mass": None,
               "slave.inertia": [[0.61, 0.3], [0.3, 0.61]]}
    assert substeps_nd(load_scenario("paper", coupled)) == 17


def test_substeps_refuse_a_mode_too_fast_naming_the_key():
    sc = load_scenario("paper", {"dof": 3, "environment.walls": [
        {"type": "sphere", "centre": [0.0, 0.0, 0.0], "radius": 0.01, "stiffness": 1e12}]})
    with pytest.raises(ScenarioError, match=r"environment\.walls\.0\.stiffness: the plant mode"):
        substeps_nd(sc)


def test_setpoint_table_is_the_1dof_table_along_x_and_the_direction_otherwise():
    sc1, sc = load_scenario("paper"), load_scenario("paper", ["dof=3"])
    one = setpoint_table(sc1.human.setpoint, float(sc1.sample_rate), sc1.n_samples, 2)
    table = setpoint_table_nd(sc, 2)
    assert table.shape == (2 * 2 * sc.n_samples + 1, 6)
    assert np.array_equal(table[:, 0], one[0]) and np.array_equal(table[:, 3], one[1])
    assert not table[:, [1, 2, 4, 5]].any()
    u = np.array([0.6, 0.8])  # unit already: loading keeps it as given
    tilted = setpoint_table_nd(load_scenario("paper", {"dof": 2,
                                                       "human.setpoint.direction": u.tolist()}), 2)
    np.testing.assert_array_equal(tilted[:, :2], np.outer(one[0], u))
    np.testing.assert_array_equal(tilted[:, 3:5], np.outer(one[1], u))
    assert not tilted[:, [2, 5]].any()  # dof = 2: z stays 0


def test_port_forces_on_hand_computed_values():
    """K_h = 20 N/m, B_h = 4 Ns/m per axis: F_h = (20 0.1 - 4 0.1, 20 0.2 + 4 0.1, -20 0.05)
    = (1.6, 4.4, -1.0) N. The paper wall of normal (0.6, 0.8, 0) at -0.2 m, the slave at
    (-0.3, -0.1, 0): d = -0.2 - (-0.18 - 0.08) = 0.06 m, F_e = 450 N/m 0.06 m n = 27 n N
    before 7.8 s, 2000 0.06 = 120 n N after (the paper's segments, no wall damping)."""
    sc = load_scenario("paper", {"dof": 3, "environment.wall_normal": [0.6, 0.8, 0.0]})
    p = plant_nd(sc)
    for t, F_n in ((1.0, 27.0), (8.0, 120.0)):
        F_h, F_e = port_forces_nd(t, (0.0, 0.0, 0.05), (0.1, 0.0, 0.0), (-0.3, -0.1, 0.0),
                                  (0.5, -0.2, 0.3), p, (0.1, 0.2, 0.0), (0.0, 0.1, 0.0))
        np.testing.assert_allclose(F_h, (1.6, 4.4, -1.0), rtol=1e-14)
        np.testing.assert_allclose(F_e, (0.6 * F_n, 0.8 * F_n, 0.0), rtol=1e-12)
    # out of contact: nothing
    assert port_forces_nd(1.0, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, p, (0.0,) * 3,
                          (0.0,) * 3)[1] == (0.0, 0.0, 0.0)
    assert setpoint_table_bytes_nd(sc.n_samples, 2) == setpoint_table_nd(sc, 2).nbytes


def test_divergence_on_any_component():
    x = np.zeros(N_STATE_ND)
    assert not diverged_nd(x)
    x[X_ND.q_s + 1] = 10.5  # the slave's y beyond DIVERGENCE_LIMIT = 10 m
    assert diverged_nd(x)
    x[X_ND.q_s + 1], x[X_ND.v_m + 2] = 0.0, math.nan
    assert diverged_nd(x)
    x[X_ND.v_m + 2], x[X_ND.W_e] = 0.0, 1e6  # energies are not states that diverge
    assert not diverged_nd(x)
