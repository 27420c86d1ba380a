"""The n-DOF plant: devices (eq. 1) on 3-vectors, the operator and every wall, RK4 per period.

The structure of the 1-DOF `telepass.sim.plant._rk4_period`, on vectors of `N_AXES` = 3
components kept in tuples (registers, no allocation per stage): the same substeps, stage
times and set-point stages, and per axis the same operations in the same order, so that a
diagonal device driven along x by forces along x gives the 1-DOF state on x bit for bit
(y, z stay exactly 0: every term there is 0 * something or 0 + 0). Sums over axes are taken
x, y, z from the x term (nd-spec "Notation").

- devices, eq. (1): `a = M^-1 (F_ext + F_act - B v)`; a diagonal M divides per axis
  (`device_acceleration`), a full one multiplies by its inverse, computed once by `plant_nd`;
- operator: `human_force` per axis to the set-point `sim.setpoints_nd.trajectory`, read from a
  table of every half RK4 stage (`setpoint_table_nd`);
- environment: the paper's wall, the plane of normal `environment.wall_normal` at
  `wall_position` (`contact_forces.plane_force3`, its stiffness segments and damping), plus
  every `[[environment.walls]]` (`contact_forces.wall_force3`: planes, boxes, spheres,
  friction), each with its own segments;
- powers `F . v` (summed x, y, z) integrated into W_m, W_s, W_h, W_e as in 1-DOF.

A dof = 2 scenario is embedded in 3 axes: z mass 1 kg, damping 0, no force on z (a box's
z half extent is infinite, so its nearest face is never z).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from telepass.analysis.axes import wall_normal
from telepass.config.devices import device_axes
from telepass.errors import ScenarioError
from telepass.sim.contact_forces import W_B, WALL_WIDTH, dot3, plane_force3, wall_force3, wall_table
from telepass.sim.jit import JIT
from telepass.sim.models import device_acceleration, human_force, stiffness_at
from telepass.sim.nd import N_AXES
from telepass.sim.plant import DIVERGENCE_LIMIT
from telepass.sim.records import Vec, columns, reader, width, writer
from telepass.sim.setpoints import stage_count
from telepass.sim.setpoints_nd import trajectory


class PlantND(NamedTuple):
    """The physical chain of an n-DOF run (SI units; vectors x, y, z; row-major matrices)."""

    master_mass: Vec[N_AXES]  # kg, the diagonal of M (the divisor when not `master_full`)
    master_inverse: Vec[N_AXES * N_AXES]  # 1/kg, M^-1, used when `master_full`
    master_full: bool  # M has off-diagonal entries
    master_damping: Vec[N_AXES]  # Ns/m, per axis
    slave_mass: Vec[N_AXES]
    slave_inverse: Vec[N_AXES * N_AXES]
    slave_full: bool
    slave_damping: Vec[N_AXES]
    q_m0: Vec[N_AXES]  # m, initial positions, at rest
    q_s0: Vec[N_AXES]
    human_stiffness: float  # N/m, K_h on every axis
    human_damping: float  # Ns/m, B_h
    wall_normal: Vec[N_AXES]  # unit, the paper wall's outward normal
    wall_position: float  # m, n . q on the paper wall
    wall_damping: float  # Ns/m, along its normal, in contact only
    starts: np.ndarray  # s, the paper wall's stiffness segments
    stiffnesses: np.ndarray  # N/m


class WalledPlantND(NamedTuple):
    """A `PlantND` (its fields first, in order) with further walls. A type of its own, as
    the 1-DOF `WalledPlant`: numba compiles a run with further walls apart, and the paper's
    RK4 stage keeps no trace of them (measured with benchmarks/bench_plant_nd.py: the wall
    loop, even never entered, made the 15 s paper plant 6x as slow, 3.6 -> 22 ms). The
    walls' call per stage is not inlined (an inlined overload made it ~1.5x faster but
    numba warns about its IR at every compile)."""

    master_mass: Vec[N_AXES]
    master_inverse: Vec[N_AXES * N_AXES]
    master_full: bool
    master_damping: Vec[N_AXES]
    slave_mass: Vec[N_AXES]
    slave_inverse: Vec[N_AXES * N_AXES]
    slave_full: bool
    slave_damping: Vec[N_AXES]
    q_m0: Vec[N_AXES]
    q_s0: Vec[N_AXES]
    human_stiffness: float
    human_damping: float
    wall_normal: Vec[N_AXES]
    wall_position: float
    wall_damping: float
    starts: np.ndarray
    stiffnesses: np.ndarray
    walls: np.ndarray  # `contact_forces.wall_table` of the further walls, flat (w * WALL_WIDTH)
    wall_starts: np.ndarray  # s, wall w's segments at w * wall_slots ... (inf past its last)
    wall_stiffnesses: np.ndarray  # N/m, likewise
    wall_slots: int  # segment slots per further wall


if WalledPlantND._fields[:len(PlantND._fields)] != PlantND._fields:
    raise TypeError("WalledPlantND must begin with the fields of PlantND, in order")


class PlantStateND(NamedTuple):
    """What the n-DOF plant integrates, from rest and zero work at t = 0 (its row: `X_ND`)."""

    q_m: Vec[N_AXES]  # m
    v_m: Vec[N_AXES]  # m/s
    q_s: Vec[N_AXES]  # m
    v_s: Vec[N_AXES]  # m/s
    W_m: float  # J, work of actuator m on the master
    W_s: float  # J, work of actuator s on the slave
    W_h: float  # J, work of the operator on the master
    W_e: float  # J, work of the environment (every wall) on the slave


N_STATE_ND = width(PlantStateND)
X_ND = columns(PlantStateND)  # X_ND.q_s + 1: the column of q_s's y component
read_state_nd = reader(PlantStateND, inline=True)
store_state_nd = writer(PlantStateND)
plant_from_row_nd = reader(PlantND)
walled_plant_from_row_nd = reader(WalledPlantND)


def _padded(values, fill: float = 0.0) -> tuple[float, ...]:
    out = [fill] * N_AXES
    out[:len(values)] = [float(v) for v in values]
    return tuple(out)


def _device(axes) -> dict[str, object]:
    """mass, inverse, full, damping of a `DeviceAxes`, embedded in 3 axes (1 kg beyond dof)."""
    dof = len(axes.damping)
    M = np.eye(N_AXES)
    M[:dof, :dof] = axes.inertia
    full = bool(np.any(M != np.diag(np.diag(M))))
    return {"mass": _padded(np.diag(M)), "inverse": _padded(np.linalg.inv(M).ravel()),
            "full": full, "damping": _padded(axes.damping)}


def plant_nd(scenario) -> PlantND | WalledPlantND:
    """The scenario's devices, operator and walls as `rk4_period_nd` takes them: a
    `WalledPlantND` where there are further walls."""
    env, dof = scenario.environment, scenario.dof
    m, s = (_device(device_axes(scenario, site)) for site in ("master", "slave"))
    base = PlantND(
        master_mass=m["mass"], master_inverse=m["inverse"], master_full=m["full"],
        master_damping=m["damping"], slave_mass=s["mass"], slave_inverse=s["inverse"],
        slave_full=s["full"], slave_damping=s["damping"],
        q_m0=_padded(device_axes(scenario, "master").initial_position),
        q_s0=_padded(device_axes(scenario, "slave").initial_position),
        human_stiffness=float(scenario.human.stiffness),
        human_damping=float(scenario.human.damping),
        wall_normal=_padded(wall_normal(scenario)), wall_position=float(env.wall_position),
        wall_damping=float(env.damping),
        starts=np.array([seg.start for seg in env.segments], dtype=float),
        stiffnesses=np.array([seg.stiffness for seg in env.segments], dtype=float))
    if not env.walls:
        return base
    table = wall_table(env.walls)
    if dof == 2:  # no face of a box along the absent z axis
        table[:, W_B + 2] = np.inf
    schedules = [wall.schedule() for wall in env.walls]
    slots = max(len(seg) for seg in schedules)
    starts = np.full((len(schedules), slots), np.inf)
    stiffnesses = np.zeros((len(schedules), slots))
    for w, segments in enumerate(schedules):
        starts[w, :len(segments)] = [seg.start for seg in segments]
        stiffnesses[w, :len(segments)] = [seg.stiffness for seg in segments]
    return WalledPlantND(*base, walls=table.ravel(), wall_starts=starts.ravel(),
                         wall_stiffnesses=stiffnesses.ravel(), wall_slots=slots)


def initial_state_nd(plant: PlantND) -> np.ndarray:
    """The state row at t = 0: at the initial positions, at rest, no work done."""
    x = np.zeros(N_STATE_ND)
    x[X_ND.q_m:X_ND.q_m + N_AXES] = plant.q_m0
    x[X_ND.q_s:X_ND.q_s + N_AXES] = plant.q_s0
    return x


def smallest_mass(axes) -> float:
    """The smallest eigenvalue of a device's inertia, kg (a diagonal one: its least entry,
    as given, so an isotropic device gives its mass bit for bit)."""
    M = axes.inertia
    if not np.any(M != np.diag(np.diag(M))):
        return float(np.diag(M).min())
    return float(np.linalg.eigvalsh(M)[0])


def substeps_nd(scenario) -> int:
    """RK4 steps per sample period: the 1-DOF `simulate.plant_substeps` rule, each mode on
    the smallest eigenvalue of its device's inertia and the largest of its dampings (so an
    isotropic device gives the 1-DOF count). A further wall's damping rate takes the larger
    of its normal damping and its viscous friction; Coulomb friction's regularised slope
    (mu_c F_n / v_eps) depends on the force and is not counted. Refuses (ScenarioError naming
    the key) a mode that needs more than MAX_SUBSTEPS steps."""
    from telepass.sim.simulate import MAX_RATE_STEP, MAX_SUBSTEPS  # it runs dof > 1 here

    master, slave = device_axes(scenario, "master"), device_axes(scenario, "slave")
    M, S = smallest_mass(master), smallest_mass(slave)
    B_m, B_s = float(master.damping.max()), float(slave.damping.max())
    h, e = scenario.human, scenario.environment
    stiffest = max(range(len(e.segments)), key=lambda i: e.segments[i].stiffness)
    rates = {
        "human.stiffness": math.sqrt(h.stiffness / M),
        "human.damping": (B_m + h.damping) / M,
        f"environment.segments.{stiffest}.stiffness":
            math.sqrt(e.segments[stiffest].stiffness / S),
        "environment.damping": (B_s + e.damping) / S,
    }
    for w, wall in enumerate(e.walls):
        segments = wall.schedule()
        i = max(range(len(segments)), key=lambda i: segments[i].stiffness)
        key = f"environment.walls.{w}." + (f"segments.{i}." if wall.segments else "")
        rates[key + "stiffness"] = math.sqrt(segments[i].stiffness / S)
        damper = "damping" if wall.damping >= wall.friction_viscous else "friction_viscous"
        rates[f"environment.walls.{w}.{damper}"] = (B_s + getattr(wall, damper)) / S
    key = max(rates, key=rates.__getitem__)
    steps = rates[key] / scenario.sample_rate / MAX_RATE_STEP
    if not steps <= MAX_SUBSTEPS:
        raise ScenarioError(f"scenario '{scenario.name}'", key,
                            f"the plant mode of {rates[key]:.4g} rad/s needs {steps:.4g} RK4 "
                            f"steps per sample period (limit {MAX_SUBSTEPS}); lower it or raise "
                            "sample_rate")
    return max(scenario.integrator.substeps, math.ceil(steps))


def setpoint_table_nd(scenario, n_sub: int) -> np.ndarray:
    """(x_d x y z, xdot_d x y z) at every half RK4 stage, i / (2 n_sub sample_rate) for
    i = 0 .. 2 n_sub n_samples: shape (`stage_count`, 6), m and m/s, from one
    `setpoints_nd.trajectory` call (z = 0 for dof = 2)."""
    dof, rate = scenario.dof, float(scenario.sample_rate)
    t = np.arange(stage_count(scenario.n_samples, n_sub)) / (2 * n_sub * rate)
    x_d, xdot_d = trajectory(scenario.human.setpoint, t, dof)
    table = np.zeros((len(t), 2 * N_AXES))
    table[:, :dof] = x_d
    table[:, N_AXES:N_AXES + dof] = xdot_d
    return table


def setpoint_table_bytes_nd(n_samples: int, n_sub: int) -> int:
    """Bytes of `setpoint_table_nd`'s table (a run's memory budget counts it)."""
    return stage_count(n_samples, n_sub) * 2 * N_AXES * 8


@njit(**JIT, inline="always")
def setpoint_stage_nd(sp, i):
    """(x_d, xdot_d), two 3-tuples, at stage i of `setpoint_table_nd`."""
    return (sp[i, 0], sp[i, 1], sp[i, 2]), (sp[i, 3], sp[i, 4], sp[i, 5])


def _further(plant, t, q, v, F):
    """F with the further walls' forces added: a `PlantND` has none (F itself). Compiled,
    the choice is made by type (`_further_typed`); this is the uncompiled form."""
    return _with_walls(plant, t, q, v, F) if type(plant) is WalledPlantND else F


def _with_walls(plant, t, q, v, F):
    """F plus the force of every further wall at its stiffness now (last started segment)."""
    S = plant.wall_slots
    for w in range(plant.walls.shape[0] // WALL_WIDTH):
        K = stiffness_at(plant.wall_starts[w * S:(w + 1) * S],
                         plant.wall_stiffnesses[w * S:(w + 1) * S], t)
        f = wall_force3(plant.walls[w * WALL_WIDTH:(w + 1) * WALL_WIDTH], K, q, v)
        F = (F[0] + f[0], F[1] + f[1], F[2] + f[2])
    return F


@overload(_further, jit_options=JIT)
def _further_typed(plant, t, q, v, F):
    """`_further` for numba: chosen by the type of `plant` when it compiles."""
    if getattr(plant, "instance_class", None) is not WalledPlantND:
        return lambda plant, t, q, v, F: F
    return _with_walls


@njit(**JIT, inline="always")
def port_forces_nd(t, q_m, v_m, q_s, v_s, plant, xd, xdotd):
    """(F_h on the master, F_e on the slave), two 3-tuples, at time t."""
    K_h, B_h = plant.human_stiffness, plant.human_damping
    F_h = (human_force(K_h, B_h, xd[0], xdotd[0], q_m[0], v_m[0]),
           human_force(K_h, B_h, xd[1], xdotd[1], q_m[1], v_m[1]),
           human_force(K_h, B_h, xd[2], xdotd[2], q_m[2], v_m[2]))
    F_e = plane_force3(plant.wall_normal, plant.wall_position,
                       stiffness_at(plant.starts, plant.stiffnesses, t), plant.wall_damping,
                       q_s, v_s)
    return F_h, _further(plant, t, q_s, v_s, F_e)


@njit(**JIT, inline="always")
def acceleration_nd(mass, inverse, full, damping, v, F):
    """Eq. (1) on 3-vectors: M^-1 (F - B v), F the total force; per axis `(F_i - B_i v_i) /
    M_i` (as `device_acceleration`) unless `full`, then the rows of `inverse` times it."""
    if not full:
        return (device_acceleration(mass[0], damping[0], v[0], F[0]),
                device_acceleration(mass[1], damping[1], v[1], F[1]),
                device_acceleration(mass[2], damping[2], v[2], F[2]))
    r = (F[0] - damping[0] * v[0], F[1] - damping[1] * v[1], F[2] - damping[2] * v[2])
    return (inverse[0] * r[0] + inverse[1] * r[1] + inverse[2] * r[2],
            inverse[3] * r[0] + inverse[4] * r[1] + inverse[5] * r[2],
            inverse[6] * r[0] + inverse[7] * r[1] + inverse[8] * r[2])


@njit(**JIT, inline="always")
def _add(a, b):
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


@njit(**JIT, inline="always")
def _rates(t, q_m, v_m, q_s, v_s, plant, xd, xdotd, Fm, Fs):
    """Accelerations (eq. 1) and the powers of actuator m, actuator s, human, environment."""
    F_h, F_e = port_forces_nd(t, q_m, v_m, q_s, v_s, plant, xd, xdotd)
    a_m = acceleration_nd(plant.master_mass, plant.master_inverse, plant.master_full,
                          plant.master_damping, v_m, _add(F_h, Fm))
    a_s = acceleration_nd(plant.slave_mass, plant.slave_inverse, plant.slave_full,
                          plant.slave_damping, v_s, _add(F_e, Fs))
    return a_m, a_s, dot3(Fm, v_m), dot3(Fs, v_s), dot3(F_h, v_m), dot3(F_e, v_s)


@njit(**JIT, inline="always")
def _ahead(q, h, v):
    """q + h v per axis (an RK4 stage's state)."""
    return q[0] + h * v[0], q[1] + h * v[1], q[2] + h * v[2]


@njit(**JIT, inline="always")
def _rk4(q, c, k1, k2, k3, k4):
    """q + c (k1 + 2 k2 + 2 k3 + k4) per axis, as the 1-DOF step sums it."""
    return (q[0] + c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            q[1] + c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            q[2] + c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]))


@njit(**JIT)
def rk4_period_nd(k, T, n_sub, x, plant, sp, Fm, Fs):
    """Advance the state row `x` (`PlantStateND`) in place over period k with the held
    forces Fm, Fs (3-tuples, N): n_sub RK4 steps of h = T / n_sub, the set-point read at
    stage (k n_sub + j) 2 (+1, +2) of `setpoint_table_nd` `sp` (`_rk4_period`'s stages)."""
    h = T / n_sub
    c = h / 6.0
    s = read_state_nd(x)
    q_m, v_m, q_s, v_s = s.q_m, s.v_m, s.q_s, s.v_s
    W_m, W_s, W_h, W_e = s.W_m, s.W_s, s.W_h, s.W_e
    for j in range(n_sub):
        i0 = (k * n_sub + j) * 2
        t = (k + j / n_sub) * T
        xd, xdotd = setpoint_stage_nd(sp, i0)
        xd_mid, xdotd_mid = setpoint_stage_nd(sp, i0 + 1)
        xd_end, xdotd_end = setpoint_stage_nd(sp, i0 + 2)
        a1m, a1s, p1m, p1s, p1h, p1e = _rates(t, q_m, v_m, q_s, v_s, plant, xd, xdotd, Fm, Fs)
        qm2, vm2 = _ahead(q_m, 0.5 * h, v_m), _ahead(v_m, 0.5 * h, a1m)
        qs2, vs2 = _ahead(q_s, 0.5 * h, v_s), _ahead(v_s, 0.5 * h, a1s)
        a2m, a2s, p2m, p2s, p2h, p2e = _rates(t + 0.5 * h, qm2, vm2, qs2, vs2, plant, xd_mid,
                                              xdotd_mid, Fm, Fs)
        qm3, vm3 = _ahead(q_m, 0.5 * h, vm2), _ahead(v_m, 0.5 * h, a2m)
        qs3, vs3 = _ahead(q_s, 0.5 * h, vs2), _ahead(v_s, 0.5 * h, a2s)
        a3m, a3s, p3m, p3s, p3h, p3e = _rates(t + 0.5 * h, qm3, vm3, qs3, vs3, plant, xd_mid,
                                              xdotd_mid, Fm, Fs)
        qm4, vm4 = _ahead(q_m, h, vm3), _ahead(v_m, h, a3m)
        qs4, vs4 = _ahead(q_s, h, vs3), _ahead(v_s, h, a3s)
        a4m, a4s, p4m, p4s, p4h, p4e = _rates(t + h, qm4, vm4, qs4, vs4, plant, xd_end,
                                              xdotd_end, Fm, Fs)
        q_m, v_m = _rk4(q_m, c, v_m, vm2, vm3, vm4), _rk4(v_m, c, a1m, a2m, a3m, a4m)
        q_s, v_s = _rk4(q_s, c, v_s, vs2, vs3, vs4), _rk4(v_s, c, a1s, a2s, a3s, a4s)
        W_m += c * (p1m + 2.0 * p2m + 2.0 * p3m + p4m)
        W_s += c * (p1s + 2.0 * p2s + 2.0 * p3s + p4s)
        W_h += c * (p1h + 2.0 * p2h + 2.0 * p3h + p4h)
        W_e += c * (p1e + 2.0 * p2e + 2.0 * p3e + p4e)
    store_state_nd(x, PlantStateND(q_m=q_m, v_m=v_m, q_s=q_s, v_s=v_s, W_m=W_m, W_s=W_s,
                                   W_h=W_h, W_e=W_e))


@njit(**JIT, inline="always")
def _bounded(u):
    return (math.isfinite(u[0]) and math.isfinite(u[1]) and math.isfinite(u[2])
            and max(abs(u[0]), abs(u[1]), abs(u[2])) <= DIVERGENCE_LIMIT)


@njit(**JIT)
def diverged_nd(x):
    """True when any component of q_m, v_m, q_s, v_s is non-finite or beyond
    `DIVERGENCE_LIMIT` (m or m/s), as the 1-DOF loop judges its state."""
    s = read_state_nd(x)
    return not (_bounded(s.q_m) and _bounded(s.v_m) and _bounded(s.q_s) and _bounded(s.v_s))
