"""The plant of the compiled run: signal rows, port forces and the RK4 step over one period.

Data in, arrays out: the build step (`telepass.simulate`) turns a scenario into flat numbers;
nothing here touches a Python object. The sites and the channel that compose a sample around
this step are in `telepass.sim.sites` and `telepass.sim.loop`, which state the timing convention.
The
output rows are the physical (true) positions and forces.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from telepass.sim.contact_forces import plane_force_1d
from telepass.sim.jit import JIT
from telepass.sim.models import device_acceleration, human_force, stiffness_at
from telepass.sim.records import Vec, batch_reader, columns, reader, width, writer
from telepass.sim.setpoints import setpoint_stage

DIVERGENCE_LIMIT = 10.0  # m or m/s: a state beyond this is reported as diverged
# Largest (rate x RK4 step): keeps the plant integration accurate, far inside RK4's stability
# (`telepass.sim.simulate.plant_substeps`, `telepass.sim.nd.plant.substeps_nd`).
MAX_RATE_STEP = 0.05
MAX_SUBSTEPS = 1000  # walls up to ~1.5e9 N/m on the paper's slave at 1 kHz
# Further walls in 1-DOF (`[[environment.walls]]`: planes of normal +1 or -1), at most
# MAX_WALLS with at most MAX_WALL_SEGMENTS stiffness segments each
MAX_WALLS, MAX_WALL_SEGMENTS = 2, 4
ABSENT = -np.inf  # the offset of a wall that is not there: never in contact


class Plant(NamedTuple):
    """The physical chain the sites act on: devices (eq. 1), operator and environment."""

    master_mass: float  # kg
    master_damping: float  # Ns/m
    slave_mass: float  # kg
    slave_damping: float  # Ns/m
    q_m0: float  # m, initial positions, at rest
    q_s0: float  # m
    # (K_h N/m, B_h Ns/m, *`telepass.sim.setpoints.setpoint_parameters` of the set-point)
    human: np.ndarray
    wall_position: float  # m, the paper's wall: the plane wall_sign q = wall_position
    wall_damping: float  # Ns/m, in contact only
    starts: np.ndarray  # s, start of each stiffness segment
    stiffnesses: np.ndarray  # N/m, of each segment
    wall_sign: float = 1.0  # its normal, +1 (the paper's: solid below) or -1


class WalledPlant(NamedTuple):
    """A `Plant` (its fields first, in order) with further walls: 1-DOF planes of normal +1
    or -1, each with its offset (m; ABSENT: not there), damping (Ns/m), segments' starts (s;
    inf past its last) and stiffnesses (N/m). A type of its own: numba compiles the run of a
    scenario with further walls apart, and the paper's RK4 stage keeps no trace of them
    (measured with bench_c.py: a test for them there, even one never taken, made its period
    up to 3x as slow; always adding absent ones, 9-16 % slower). Its units: as `Plant`'s."""

    master_mass: float
    master_damping: float
    slave_mass: float
    slave_damping: float
    q_m0: float
    q_s0: float
    human: np.ndarray
    wall_position: float
    wall_damping: float
    starts: np.ndarray
    stiffnesses: np.ndarray
    wall_sign: float
    wall_signs: Vec[MAX_WALLS]
    wall_offsets: Vec[MAX_WALLS]
    wall_dampings: Vec[MAX_WALLS]
    wall_starts: Vec[MAX_WALLS * MAX_WALL_SEGMENTS]
    wall_stiffnesses: Vec[MAX_WALLS * MAX_WALL_SEGMENTS]


if WalledPlant._fields[:len(Plant._fields)] != Plant._fields:  # `simulate.plant` relies on it
    raise TypeError("WalledPlant must begin with the fields of Plant, in order")


# Its flat forms (`telepass.sim.records`): the scalars as a row, the arrays beside it; a
# batch's run i (`records.stack`).
plant_from_row = reader(Plant)
plant_at = batch_reader(Plant, inline=True)


class PlantState(NamedTuple):
    """What the plant integrates, from rest and zero work at t = 0 (its row: `x`)."""

    q_m: float  # m
    v_m: float  # m/s
    q_s: float  # m
    v_s: float  # m/s
    W_m: float  # J, work of actuator m on the master
    W_s: float  # J, work of actuator s on the slave
    W_h: float  # J, work of the operator on the master
    W_e: float  # J, work of the environment on the slave


N_STATE = width(PlantState)
X = columns(PlantState)  # X.q_m: the column of q_m in `x`
_read_state = reader(PlantState, inline=True)
_store_state = writer(PlantState)

@njit(**JIT, inline="always")
def _port_forces(t, q_m, v_m, q_s, v_s, plant, x_d, xdot_d):
    """F_h on the master and F_e on the slave at time t."""
    F_h = human_force(plant.human[0], plant.human[1], x_d, xdot_d, q_m, v_m)
    F_e = plane_force_1d(plant.wall_sign, plant.wall_position,
                         stiffness_at(plant.starts, plant.stiffnesses, t), plant.wall_damping,
                         q_s, v_s)
    return F_h, _further(plant, F_e, t, q_s, v_s)


def _further(plant, F_e, t, q_s, v_s):
    """F_e with the further walls' forces added: a `Plant` has none (F_e itself, no sum: the
    paper's F_e bit for bit). Compiled, the choice is made by type (`_further_typed`); this
    is the uncompiled form (NUMBA_DISABLE_JIT)."""
    return _with_walls(plant, F_e, t, q_s, v_s) if type(plant) is WalledPlant else F_e


def _with_walls(plant, F_e, t, q_s, v_s):
    """F_e plus each further wall's force (a fixed count, unrolled; an absent one adds 0.0)."""
    for w in range(MAX_WALLS):
        c = w * MAX_WALL_SEGMENTS
        K = plant.wall_stiffnesses[c]  # its last segment that has started
        for j in range(1, MAX_WALL_SEGMENTS):
            K = plant.wall_stiffnesses[c + j] if plant.wall_starts[c + j] <= t else K
        F_e += plane_force_1d(plant.wall_signs[w], plant.wall_offsets[w], K,
                              plant.wall_dampings[w], q_s, v_s)
    return F_e


@overload(_further, jit_options=JIT)
def _further_typed(plant, F_e, t, q_s, v_s):
    """`_further` for numba: chosen by the type of `plant` when it compiles."""
    if getattr(plant, "instance_class", None) is not WalledPlant:
        return lambda plant, F_e, t, q_s, v_s: F_e
    return _with_walls


@njit(**JIT, inline="always")
def _rates(t, q_m, v_m, q_s, v_s, plant, x_d, xdot_d, Fm, Fs):
    """Accelerations (eq. 1) and the powers of actuator m, actuator s, human, environment."""
    F_h, F_e = _port_forces(t, q_m, v_m, q_s, v_s, plant, x_d, xdot_d)
    a_m = device_acceleration(plant.master_mass, plant.master_damping, v_m, F_h + Fm)
    a_s = device_acceleration(plant.slave_mass, plant.slave_damping, v_s, F_e + Fs)
    return a_m, a_s, Fm * v_m, Fs * v_s, F_h * v_m, F_e * v_s


@njit(**JIT)
def _rk4_period(k, T, n_sub, x, plant, sp, sample_rate, x_d, xdot_d, Fm, Fs):
    """Advance the plant state `x` in place over period k with held forces.

    The set-point is taken at every half RK4 step, stage i = k*2*n_sub + ... (`setpoint_stage`);
    (x_d, xdot_d) is its value at the start of the period; returns its value at the end (the
    next sample's), so a computed set-point is evaluated once per stage. The state lives in
    scalars inside the period (registers, not memory): 2.3x faster.
    """
    h = T / n_sub
    c = h / 6.0
    s = _read_state(x)
    q_m, v_m, q_s, v_s = s.q_m, s.v_m, s.q_s, s.v_s
    W_m, W_s, W_h, W_e = s.W_m, s.W_s, s.W_h, s.W_e
    for j in range(n_sub):
        i0 = (k * n_sub + j) * 2
        t = (k + j / n_sub) * T
        xd_mid, xdotd_mid = setpoint_stage(sp, plant.human, i0 + 1, n_sub, sample_rate)
        xd_end, xdotd_end = setpoint_stage(sp, plant.human, i0 + 2, n_sub, sample_rate)
        a1m, a1s, p1m, p1s, p1h, p1e = _rates(t, q_m, v_m, q_s, v_s, plant, x_d, xdot_d, Fm, Fs)
        qm2, vm2 = q_m + 0.5 * h * v_m, v_m + 0.5 * h * a1m
        qs2, vs2 = q_s + 0.5 * h * v_s, v_s + 0.5 * h * a1s
        a2m, a2s, p2m, p2s, p2h, p2e = _rates(t + 0.5 * h, qm2, vm2, qs2, vs2, plant, xd_mid,
                                              xdotd_mid, Fm, Fs)
        qm3, vm3 = q_m + 0.5 * h * vm2, v_m + 0.5 * h * a2m
        qs3, vs3 = q_s + 0.5 * h * vs2, v_s + 0.5 * h * a2s
        a3m, a3s, p3m, p3s, p3h, p3e = _rates(t + 0.5 * h, qm3, vm3, qs3, vs3, plant, xd_mid,
                                              xdotd_mid, Fm, Fs)
        qm4, vm4 = q_m + h * vm3, v_m + h * a3m
        qs4, vs4 = q_s + h * vs3, v_s + h * a3s
        a4m, a4s, p4m, p4s, p4h, p4e = _rates(t + h, qm4, vm4, qs4, vs4, plant, xd_end,
                                              xdotd_end, Fm, Fs)
        q_m += c * (v_m + 2.0 * vm2 + 2.0 * vm3 + vm4)
        v_m += c * (a1m + 2.0 * a2m + 2.0 * a3m + a4m)
        q_s += c * (v_s + 2.0 * vs2 + 2.0 * vs3 + vs4)
        v_s += c * (a1s + 2.0 * a2s + 2.0 * a3s + a4s)
        W_m += c * (p1m + 2.0 * p2m + 2.0 * p3m + p4m)
        W_s += c * (p1s + 2.0 * p2s + 2.0 * p3s + p4s)
        W_h += c * (p1h + 2.0 * p2h + 2.0 * p3h + p4h)
        W_e += c * (p1e + 2.0 * p2e + 2.0 * p3e + p4e)
        x_d, xdot_d = xd_end, xdotd_end
    _store_state(x, PlantState(q_m=q_m, v_m=v_m, q_s=q_s, v_s=v_s, W_m=W_m, W_s=W_s, W_h=W_h,
                               W_e=W_e))
    return x_d, xdot_d
