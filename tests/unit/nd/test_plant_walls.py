"""The walls of the n-DOF plant: the 3-tuple wall forces equal the buffer forms, the plant's
energy balance on a tilted wall and in a corner with friction, and rotation equivariance."""

import math

import numpy as np
import pytest

from telepass.config.loading import load_scenario
from telepass.sim.contact_forces import (
    plane_force3,
    plane_force_1d,
    spring_energy,
    wall_force,
    wall_force3,
    wall_table,
)
from telepass.sim.models import stiffness_at
from telepass.sim.nd.plant import (
    X_ND,
    initial_state_nd,
    plant_nd,
    rk4_period_nd,
    setpoint_table_nd,
    substeps_nd,
)

FRICTION = {"damping": 5.0, "friction_viscous": 2.0, "friction_coulomb": 0.3,
            "friction_velocity": 1e-3}
TILTED = [{"type": "plane", "normal": [1.0, 0.5, 0.2], "offset": -0.01, "stiffness": 2000.0,
           **FRICTION}]
CORNER = [{"type": "plane", "normal": [1.0, 0.0, 0.0], "offset": -0.01, "stiffness": 2000.0,
           **FRICTION},
          {"type": "plane", "normal": [0.0, 1.0, 0.0], "offset": -0.01,
           "segments": [{"start": 0.0, "stiffness": 1000.0}, {"start": 0.5, "stiffness": 3000.0}],
           **FRICTION}]
SOLIDS = [{"type": "box", "centre": [0.0, -0.03, 0.01], "half_extents": [0.02, 0.025, 0.03],
           "stiffness": 1500.0, **FRICTION},
          {"type": "sphere", "centre": [-0.01, 0.0, -0.01], "radius": 0.02, "stiffness": 800.0,
           **FRICTION}]


def _walls(walls, dof=3):
    return load_scenario("paper", {"dof": dof, "environment.walls": walls}).environment.walls


def test_tuple_wall_forces_are_the_buffer_forms_bit_for_bit():
    """`wall_force3` (registers) against `wall_force` (buffers) at random states inside and
    around planes, a box and a sphere with friction: == on every component."""
    table = wall_table(_walls(TILTED + CORNER + SOLIDS))
    rng = np.random.default_rng(7)
    inside = 0
    for row in table:
        for _ in range(200):
            q, v = rng.uniform(-0.05, 0.05, 3), rng.normal(0.0, 0.1, 3)
            out, normal = np.zeros(3), np.zeros(3)
            d, _ = wall_force(row, 1234.0, q, v, normal, out)
            inside += d > 0.0
            assert wall_force3(row, 1234.0, tuple(q), tuple(v)) == tuple(out)
    assert inside > 100  # both branches taken


def test_a_dof2_box_is_the_2d_box():
    """dof = 2: `plant_nd` makes a box's z half extent infinite, so on the plane z = 0 its
    force is the 2-vector `wall_force`'s (z: 0)."""
    box = [{"type": "box", "centre": [0.0, 0.01], "half_extents": [0.02, 0.03],
            "stiffness": 1500.0, **FRICTION}]
    sc = load_scenario("paper", {"dof": 2, "environment.walls": box})
    row3, row2 = plant_nd(sc).walls, wall_table(sc.environment.walls)[0]
    rng = np.random.default_rng(3)
    for _ in range(200):
        q, v = rng.uniform(-0.04, 0.04, 2), rng.normal(0.0, 0.1, 2)
        out = np.zeros(2)
        wall_force(row2, 1500.0, q, v, np.zeros(2), out)
        assert wall_force3(row3, 1500.0, (*q, 0.0), (*v, 0.0)) == (*out, 0.0)


def test_the_paper_plane_along_x_is_the_1dof_wall():
    for q, v in [(-0.25, 0.1), (-0.2, -0.3), (-0.1, 0.0), (-0.2001, 1.0)]:
        assert plane_force3((1.0, 0.0, 0.0), -0.2, 2000.0, 3.0, (q, 0.0, 0.0), (v, 0.0, 0.0)) \
            == (plane_force_1d(1.0, -0.2, 2000.0, 3.0, q, v), 0.0, 0.0)


def _drive(scenario, periods, Fs):
    """Run the plant `periods` periods with no master actuator and the slave force Fs(t);
    the states after each period, the first row at t = 0."""
    p, n_sub = plant_nd(scenario), substeps_nd(scenario)
    sp, T = setpoint_table_nd(scenario, n_sub), 1.0 / scenario.sample_rate
    x = initial_state_nd(p)
    states = [x.copy()]
    for k in range(periods):
        rk4_period_nd(k, T, n_sub, x, p, sp, (0.0, 0.0, 0.0), Fs(k * T))
        states.append(x.copy())
    return p, np.array(states)


def _push(t):
    """Into the walls (-x, -y), sliding along them in z back and forth (N)."""
    return (-2.0, -1.5, 1.5 * math.sin(2.0 * math.pi * t))


def _walls_of(p, t):
    """(row, K now) of every wall of the plant, the paper wall as a frictionless plane."""
    paper = np.zeros(12)
    paper[1], paper[5], paper[6:9] = p.wall_damping, p.wall_position, p.wall_normal
    paper[4] = 1.0  # v_eps: any positive value (it has no friction)
    rows = [(paper, stiffness_at(p.starts, p.stiffnesses, t))]
    S = p.wall_slots
    for w in range(len(p.walls) // 12):
        rows.append((p.walls[12 * w:12 * w + 12],
                     stiffness_at(p.wall_starts[w * S:w * S + S],
                                  p.wall_stiffnesses[w * S:w * S + S], t)))
    return rows


def _inertia(p, site):
    """M of a site's device, kg (a full one from its inverse)."""
    if getattr(p, f"{site}_full"):
        return np.linalg.inv(np.reshape(getattr(p, f"{site}_inverse"), (3, 3)))
    return np.diag(getattr(p, f"{site}_mass"))


def _energies(p, x, t):
    """(kinetic, spring energy, J; power dissipated by the devices, by the walls, W) at state
    row x, from the buffer-form wall functions (not the plant's): devices B v^2 per axis; a
    wall, of its force F on the slave and spring energy U = K d^2 / 2 (dU/dt = -K d (n . v)):
    -F . v - dU/dt."""
    v_m, v_s = x[X_ND.v_m:X_ND.v_m + 3], x[X_ND.v_s:X_ND.v_s + 3]
    q_s = x[X_ND.q_s:X_ND.q_s + 3]
    kinetic = 0.5 * (v_m @ _inertia(p, "master") @ v_m + v_s @ _inertia(p, "slave") @ v_s)
    devices = np.array(p.master_damping) @ v_m ** 2 + np.array(p.slave_damping) @ v_s ** 2
    spring = walls = 0.0
    for row, K in _walls_of(p, t):
        normal, F = np.zeros(3), np.zeros(3)
        d, _ = wall_force(row, K, q_s, v_s, normal, F)
        spring += spring_energy(K, d)
        walls += -(F @ v_s) + (K * d * (normal @ v_s) if d > 0.0 else 0.0)
    return kinetic, spring, devices, walls


def _switched(p, states, rate):
    """The energy the stiffness schedules stored at once, at every sample: a segment that
    starts at sample k changes a pressed spring's energy by (K' - K) d^2 / 2 with no force
    doing work (a time-varying stiffness is not passive)."""
    jumps = np.zeros(len(states))
    for k in range(1, len(states)):
        q_s = states[k, X_ND.q_s:X_ND.q_s + 3]
        for (row, K), (_, K_before) in zip(_walls_of(p, k / rate), _walls_of(p, (k - 1) / rate),
                                           strict=True):
            if K != K_before:
                d = wall_force(row, K, q_s, q_s * 0.0, np.zeros(3), np.zeros(3))[0]
                jumps[k] += spring_energy(K, d) - spring_energy(K_before, d)
    return np.cumsum(jumps)


def _trapezoid(power, rate):
    """The integral of `power` sampled at `rate` from t = 0, at every sample."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) / rate)])


COUPLED = {"slave.mass": None,  # positive definite: eigenvalues 0.43, 0.54, 0.94 kg
           "slave.inertia": [[0.61, 0.2, 0.0], [0.2, 0.8, 0.1], [0.0, 0.1, 0.5]]}


@pytest.mark.parametrize(("walls", "device"), [(TILTED, {}), (CORNER, {}), (CORNER, COUPLED)],
                         ids=["tilted", "corner", "corner-coupled-slave"])
def test_the_plant_conserves_energy_with_friction(walls, device):
    """The work of the sources, W_h + W_m + W_s (RK4-integrated by the plant), = kinetic +
    spring energy + dissipated (device damping, wall damping and friction: trapezoid of the
    power at the samples, from the buffer-form wall functions), and the walls' own balance
    -W_e = spring energy + their dissipation; over 2 s at 10 kHz, the paper's wall tilted
    too; a slave of coupled inertia as well (kinetic energy 1/2 v^T M v). The slave is
    pushed into the walls and slides along them: friction does work.
    The corner's second wall stiffens from 1000 to 3000 N/m at 0.5 s while pressed: the
    energy that stores at once is in the budget (`_switched`). Tolerance: the trapezoid's
    error, ~1e-8 J but up to T/2 times the jump of the wall damper's power at a contact
    onset (measured 1.5e-6 J per onset), on the sources' ~0.5 J: 1e-5 relative (the walls
    dissipate ~0.04 J)."""
    sc = load_scenario("paper", {"dof": 3, "sample_rate": 10000.0, "duration": 2.0,
                                 "environment.wall_position": -0.015,
                                 "environment.wall_normal": [1.0, 1.0, 0.0],
                                 "environment.walls": walls, **device})
    p, states = _drive(sc, 20000, _push)
    assert p.slave_full == bool(device)
    t = np.arange(len(states)) / sc.sample_rate
    rows = np.array([_energies(p, x, ti) for x, ti in zip(states, t, strict=True)])
    kinetic, spring, devices, by_walls = rows.T
    dissipated_walls = _trapezoid(by_walls, sc.sample_rate)
    work = states[:, X_ND.W_m] + states[:, X_ND.W_s] + states[:, X_ND.W_h]
    scale = np.abs(work).max()
    assert dissipated_walls[-1] > 0.05 * scale  # friction and wall damping took a share
    switched = _switched(p, states, sc.sample_rate)
    assert (switched[-1] != 0.0) == (walls is CORNER)
    budget = kinetic + spring + _trapezoid(devices, sc.sample_rate) + dissipated_walls
    assert np.abs(work + switched - budget).max() < 1e-5 * scale
    wall_balance = -states[:, X_ND.W_e] + switched - spring - dissipated_walls
    assert np.abs(wall_balance).max() < 1e-5 * scale


def _rotation():
    """A rotation by 0.7 rad about the axis (1, 2, 3) / |.| (Rodrigues' formula)."""
    k = np.array([1.0, 2.0, 3.0]) / math.sqrt(14.0)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(0.7) * K + (1.0 - math.cos(0.7)) * K @ K


def _rotated(walls, R):
    out = []
    for wall in walls:
        wall = dict(wall)
        for key in ("normal", "centre"):
            if key in wall:
                wall[key] = (R @ np.array(wall[key], dtype=float)).tolist()
        out.append(wall)
    return out


def test_a_rotated_scenario_moves_as_the_rotation_of_the_unrotated_one():
    """Rotating wall normal, set-point direction, the planes and spheres and the forces by R
    rotates every state vector (1e-12 m, m/s) and leaves the works equal (1e-12 J): isotropic
    devices and friction have no preferred axis (boxes, axis-aligned, are left out)."""
    R = _rotation()
    walls = TILTED + CORNER + SOLIDS[1:]
    base = {"dof": 3, "environment.wall_position": -0.015, "duration": 1.0}
    n, u = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0), np.array([1.0, 0.0, 0.0])
    plain = load_scenario("paper", {**base, "environment.wall_normal": n.tolist(),
                                    "human.setpoint.direction": u.tolist(),
                                    "environment.walls": walls})
    turned = load_scenario("paper", {**base, "environment.wall_normal": (R @ n).tolist(),
                                     "human.setpoint.direction": (R @ u).tolist(),
                                     "environment.walls": _rotated(walls, R)})
    _, a = _drive(plain, 1000, _push)
    _, b = _drive(turned, 1000, lambda t: tuple(R @ np.array(_push(t))))
    assert np.abs(a[:, X_ND.q_s]).max() > 0.01  # it moved into the walls
    for name in ("q_m", "v_m", "q_s", "v_s"):
        c = getattr(X_ND, name)
        np.testing.assert_allclose(b[:, c:c + 3], a[:, c:c + 3] @ R.T, rtol=0, atol=1e-12)
    for name in ("W_m", "W_s", "W_h", "W_e"):
        np.testing.assert_allclose(b[:, getattr(X_ND, name)], a[:, getattr(X_ND, name)],
                                   rtol=0, atol=1e-12)
