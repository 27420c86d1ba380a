"""An n-DOF device a site drives: its measurement, and the scenario's simulated device.

The protocol is `telepass.realtime.devices.Device`'s (open, read, write, advance, now_ns,
close), with vectors: `read()` returns a `MeasurementND` and `write(force)` takes 3 floats.

Frames and signs, per axis: every vector is in the scenario's frame, the right-handed x, y, z
of its file (`environment.wall_normal`, `human.setpoint.direction`, the walls' normals are
written in it); q [m] and v [m/s] are the device's end point, F [N] the force the outside
applies to it (the operator's hand at the master, the environment at the slave), and
`write(force)` the actuator's force, each component positive along its +axis. The master
and the slave each keep their own frame (the one their q is read in); the controller relates
them through the position scaling (`controller.position_scale`, a number or a matrix: the
slave's set-point is mu q_m, so a rotation there is the rotation from the master's frame to
the slave's). A 1-DOF device is not one of these: it talks `devices.Measurement` (floats)
and its site sends version 3 datagrams; a dof = 2 device reports x and y (z is 0).

`SimulatedDeviceND` is one half of the offline n-DOF plant (`telepass.sim.nd.plant`), as
`devices.SimulatedDevice` is of the 1-DOF one: the full state row is integrated by the
kernel's own `rk4_period_nd` with the other device's force zero, and the other half is reset
to rest after each period, so two of them reproduce `telepass.simulate` bit for bit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from telepass.realtime.devices import monotonic_ns
from telepass.sim.jit import JIT
from telepass.sim.nd import N_AXES
from telepass.sim.nd.plant import (
    N_STATE_ND,
    X_ND,
    PlantND,
    WalledPlantND,
    initial_state_nd,
    plant_from_row_nd,
    port_forces_nd,
    read_state_nd,
    rk4_period_nd,
    setpoint_stage_nd,
    walled_plant_from_row_nd,
)
from telepass.sim.plant import DIVERGENCE_LIMIT
from telepass.sim.records import Vec, arrays, to_row

NAN3 = (math.nan,) * N_AXES
ZERO3 = (0.0,) * N_AXES


class MeasurementND(NamedTuple):
    """What an n-DOF device reports at a sample, 3 components each (x, y, z of the scenario's
    frame): position [m], velocity [m/s] (nan: not measured, the site differentiates q),
    port force [N], and the force noise a simulation adds [N] (0 on hardware)."""

    q: Vec[N_AXES]
    v: Vec[N_AXES] = NAN3
    F: Vec[N_AXES] = ZERO3
    noise: Vec[N_AXES] = ZERO3


@njit(**JIT, inline="always")
def _read_plant(x, k, rate, n_sub, plant, sp, out):
    s = read_state_nd(x)
    xd, xdotd = setpoint_stage_nd(sp, 2 * k * n_sub)
    F_h, F_e = port_forces_nd(k / rate, s.q_m, s.v_m, s.q_s, s.v_s, plant, xd, xdotd)
    for i in range(3):
        out[i], out[3 + i] = F_h[i], F_e[i]


@njit(**JIT, inline="always")
def _advance_plant(x, k, n_sub, rate, plant, sp, force, master):
    F = (force[0], force[1], force[2])
    Fm, Fs = (F, (0.0, 0.0, 0.0)) if master else ((0.0, 0.0, 0.0), F)
    rk4_period_nd(k, 1.0 / rate, n_sub, x, plant, sp, Fm, Fs)


# one compiled pair per plant type (`telepass.sim.nd.plant`: a run with further walls is
# compiled apart); the plant crosses as its row and arrays, as `devices.SimulatedDevice`'s
@njit(**JIT)
def _read_nd(x, k, rate, n_sub, f, plant_arrays, sp, out):
    _read_plant(x, k, rate, n_sub, plant_from_row_nd(f, *plant_arrays), sp, out)


@njit(**JIT)
def _advance_nd(x, k, n_sub, rate, f, plant_arrays, sp, force, master):
    _advance_plant(x, k, n_sub, rate, plant_from_row_nd(f, *plant_arrays), sp, force, master)


@njit(**JIT)
def _read_walled_nd(x, k, rate, n_sub, f, plant_arrays, sp, out):
    _read_plant(x, k, rate, n_sub, walled_plant_from_row_nd(f, *plant_arrays), sp, out)


@njit(**JIT)
def _advance_walled_nd(x, k, n_sub, rate, f, plant_arrays, sp, force, master):
    _advance_plant(x, k, n_sub, rate, walled_plant_from_row_nd(f, *plant_arrays), sp, force,
                   master)


class SimulatedDeviceND:
    """The master (with the operator) or the slave (with its walls) of a dof > 1 scenario."""

    def __init__(self, plant: PlantND | WalledPlantND, setpoints: np.ndarray, n_sub: int,
                 sample_rate: float, master: bool, noise: np.ndarray | None = None,
                 clock=monotonic_ns):
        self.master = master
        self.rate = float(sample_rate)
        self.n_sub = int(n_sub)
        self.sp = setpoints
        self.noise = noise  # (N_AXES, samples) of this sensor, or None
        self._f = to_row(plant)
        kind = type(plant)
        self._arrays = tuple(np.ascontiguousarray(getattr(plant, name), dtype=float)
                             for name in arrays(kind))
        self._read, self._advance = ((_read_walled_nd, _advance_walled_nd)
                                     if kind is WalledPlantND else (_read_nd, _advance_nd))
        self.x = initial_state_nd(plant)
        self._rest = self.x.copy()
        self._forces = np.zeros(6)
        self._force = np.zeros(3)
        self.k = 0
        self.now_ns = clock
        q, v = (X_ND.q_m, X_ND.v_m) if master else (X_ND.q_s, X_ND.v_s)
        self._own = slice(q, q + N_AXES), slice(v, v + N_AXES)
        work = (X_ND.W_m, X_ND.W_h) if master else (X_ND.W_s, X_ND.W_e)
        self._work = work
        self._other = [i for i in range(N_STATE_ND) if not (
            q <= i < q + N_AXES or v <= i < v + N_AXES or i in work)]

    @classmethod
    def from_scenario(cls, scenario, master: bool) -> SimulatedDeviceND:
        """This scenario's device, with the set-point table and noise the offline run uses."""
        from telepass.sim.nd.build import force_noise_nd
        from telepass.sim.nd.plant import plant_nd, setpoint_table_nd, substeps_nd

        n_sub = substeps_nd(scenario)
        noise = force_noise_nd(scenario)
        return cls(plant_nd(scenario), setpoint_table_nd(scenario, n_sub), n_sub,
                   float(scenario.sample_rate), master,
                   noise[0 if master else 1] if noise.shape[2] else None)

    def open(self) -> None:
        """Nothing to connect: the model is ready."""

    def close(self) -> None:
        """Nothing to release."""

    @property
    def position(self) -> tuple[float, ...]:
        return tuple(self.x[self._own[0]].tolist())

    @property
    def velocity(self) -> tuple[float, ...]:
        return tuple(self.x[self._own[1]].tolist())

    @property
    def work(self) -> tuple[float, float]:
        """Work of (actuator, operator) at the master, (actuator, environment) at the slave."""
        return float(self.x[self._work[0]]), float(self.x[self._work[1]])

    def diverged(self) -> bool:
        """The offline kernel's divergence test on this device's state."""
        own = np.concatenate([self.x[self._own[0]], self.x[self._own[1]]])
        return not np.isfinite(own).all() or float(np.max(np.abs(own))) > DIVERGENCE_LIMIT

    def read(self) -> MeasurementND:
        self._read(self.x, self.k, self.rate, self.n_sub, self._f, self._arrays, self.sp,
                 self._forces)
        F = self._forces[:3] if self.master else self._forces[3:]
        noise = ZERO3 if self.noise is None else tuple(self.noise[:, self.k].tolist())
        return MeasurementND(self.position, self.velocity, tuple(F.tolist()), noise)

    def write(self, force) -> None:
        self._force[:] = force

    def advance(self) -> None:
        self._advance(self.x, self.k, self.n_sub, self.rate, self._f, self._arrays, self.sp,
                    self._force, self.master)
        # the other half stays at rest, without work: it is not this device
        self.x[self._other] = self._rest[self._other]
        self.k += 1
