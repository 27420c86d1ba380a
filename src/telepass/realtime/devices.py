"""Devices a site drives: the protocol, the scenario's simulated device, a hardware skeleton.

A `Device` is what one site's loop talks to once per sample:

    device.open()            # once, before the session (connect, calibrate, enable power)
    m = device.read()        # at the sample instant: Measurement(q, v, F, noise)
    device.write(force)      # the actuator force to hold until the next write [N]
    device.advance()         # the period passes (a simulated device integrates it; a real
                             # one returns at once: time passes by itself)
    device.now_ns()          # the device's clock, monotonic nanoseconds
    device.close()           # once, after a zero force, however the run ended

Signs (one axis, SI units): q [m] and v [m/s] are positive in the same direction at both
devices; F is the force the outside applies to the device, positive along +q: the operator's
hand at the master (F_h), the environment at the slave (F_e; the scenarios' wall is below the
slave, at q_w < 0: pressed into at q < q_w, it pushes back with F_e = K_e (q_w - q) > 0);
`write(force)` drives the actuator with a force positive along +q. In free space at rest F = 0.
(`telepass.sim.plant`: M q'' + B q' = F_actuator + F_port at each device, eq. 1.) These are
the devices of a dof = 1 scenario, whose sites send version 3 datagrams; a dof = 2 or 3
scenario's devices read and write vectors, each axis with these signs, in the scenario's frame
(`telepass.realtime.devices_nd`).

`SimulatedDevice` is one half of the offline plant: the master with the scenario's operator
(spring-damper to its set-point), or the slave with its environment (walls). It calls the
offline kernel's own compiled RK4 period (`telepass.sim.plant._rk4_period`) on the full plant
state with the other device's force set to zero, and keeps only its own half (inside a period
the two devices do not interact: each one's acceleration depends on its own port force and
held actuator force only). So two simulated devices reproduce `telepass.simulate` bit for bit.

`HapticDeviceAdapter` is the skeleton of an adapter for a real 1-DOF haptic device; no vendor
SDK is a dependency. Fill in the four methods with the SDK's calls.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numba import njit

from telepass.config.dof import WALLS_NOT_IN
from telepass.errors import ScenarioError
from telepass.sim.jit import JIT
from telepass.sim.plant import (
    DIVERGENCE_LIMIT,
    N_STATE,
    Plant,
    X,
    _port_forces,
    _rk4_period,
    plant_from_row,
)
from telepass.sim.records import arrays, to_row
from telepass.sim.setpoints import setpoint_stage


class Measurement(NamedTuple):
    """What a device reports at a sample: position [m], velocity [m/s] (nan: not measured; the
    site then differentiates q), port force [N] (F_h at the master, F_e at the slave), and the
    force sensor's noise [N] a simulation adds (0 on hardware: the sensor has its own)."""

    q: float
    v: float = math.nan
    F: float = 0.0
    noise: float = 0.0


@runtime_checkable
class Device(Protocol):
    """One site's device, read and written once per sample (`open` and `close` around)."""

    def open(self) -> None: ...

    def close(self) -> None: ...

    def read(self) -> Measurement: ...

    def write(self, force: float) -> None: ...

    def advance(self) -> None: ...

    def now_ns(self) -> int: ...


def monotonic_ns() -> int:
    """The system-wide monotonic clock (the same in every process of the machine)."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


# The plant crosses as its row `f` and the tuple of its arrays (`telepass.sim.records`):
# unboxing two arrays costs far less than unboxing the record.
@njit(**JIT)
def _read(x, xd, k, rate, f, plant_arrays, out):
    plant = plant_from_row(f, *plant_arrays)
    F_h, F_e = _port_forces(k / rate, x[X.q_m], x[X.v_m], x[X.q_s], x[X.v_s], plant, xd[0],
                            xd[1])
    out[0], out[1] = F_h, F_e


@njit(**JIT)
def _advance(x, xd, k, n_sub, rate, f, plant_arrays, sp, F_m, F_s):
    plant = plant_from_row(f, *plant_arrays)
    xd[0], xd[1] = _rk4_period(k, 1.0 / rate, n_sub, x, plant, sp, rate, xd[0], xd[1], F_m, F_s)


@njit(**JIT)
def _start(xd, sp, human, n_sub, rate):
    xd[0], xd[1] = setpoint_stage(sp, human, 0, n_sub, rate)


class SimulatedDevice:
    """The master (with the operator) or the slave (with the environment) of a scenario."""

    def __init__(self, plant: Plant, setpoints: np.ndarray | None, n_sub: int,
                 sample_rate: float, master: bool, noise: np.ndarray | None = None,
                 clock=monotonic_ns):
        if type(plant) is not Plant:  # its row is read as a `Plant`'s
            raise ScenarioError("scenario", "environment.walls",
                                f"further walls are not in {WALLS_NOT_IN['realtime']} yet")
        self.master = master
        self.rate = float(sample_rate)
        self.n_sub = int(n_sub)
        self.sp = setpoints
        self.noise = noise  # this sensor's noise per sample, or None
        self._f = to_row(plant)
        self._arrays = tuple(np.ascontiguousarray(getattr(plant, name), dtype=float)
                             for name in arrays(Plant))
        self.x = np.zeros(N_STATE)
        self.x[X.q_m], self.x[X.q_s] = plant.q_m0, plant.q_s0
        self._rest = self.x.copy()
        self.xd = np.zeros(2)
        _start(self.xd, self.sp, np.ascontiguousarray(plant.human, dtype=float), self.n_sub,
               self.rate)
        self._forces = np.zeros(2)
        self.k = 0
        self.force = 0.0
        self.now_ns = clock

    @classmethod
    def from_scenario(cls, scenario, master: bool, n_sub: int | None = None,
                      setpoints: bool = True) -> SimulatedDevice:
        """This scenario's device (`setpoints`: the set-point table the offline run uses)."""
        from telepass.sim.setpoints import setpoint_table
        from telepass.sim.simulate import force_noise, plant, run_substeps

        n_sub = n_sub or run_substeps(scenario)
        sp = (setpoint_table(scenario.human.setpoint, float(scenario.sample_rate),
                             scenario.n_samples, n_sub) if setpoints else None)
        noise = force_noise(scenario)
        return cls(plant(scenario), sp, n_sub, float(scenario.sample_rate), master,
                   noise[0 if master else 1] if noise.shape[1] else None)

    def open(self) -> None:
        """Nothing to connect: the model is ready."""

    def close(self) -> None:
        """Nothing to release."""

    @property
    def position(self) -> float:
        return float(self.x[X.q_m if self.master else X.q_s])

    @property
    def velocity(self) -> float:
        return float(self.x[X.v_m if self.master else X.v_s])

    @property
    def work(self) -> tuple[float, float]:
        """Work of (actuator, operator) at the master, (actuator, environment) at the slave."""
        x = self.x
        if self.master:
            return float(x[X.W_m]), float(x[X.W_h])
        return float(x[X.W_s]), float(x[X.W_e])

    def diverged(self) -> bool:
        """The offline kernel's divergence test on this device's state."""
        q, v = self.position, self.velocity
        return not (math.isfinite(q) and math.isfinite(v)) or max(abs(q), abs(v)) > \
            DIVERGENCE_LIMIT

    def read(self) -> Measurement:
        _read(self.x, self.xd, self.k, self.rate, self._f, self._arrays, self._forces)
        noise = 0.0 if self.noise is None else float(self.noise[self.k])
        return Measurement(self.position, self.velocity,
                           float(self._forces[0 if self.master else 1]), noise)

    def write(self, force: float) -> None:
        self.force = float(force)

    def advance(self) -> None:
        F_m, F_s = (self.force, 0.0) if self.master else (0.0, self.force)
        x = self.x
        _advance(x, self.xd, self.k, self.n_sub, self.rate, self._f, self._arrays, self.sp,
                 F_m, F_s)
        # the other half stays at rest, without work: it is not this device
        other = ((X.q_s, X.v_s, X.W_s, X.W_e) if self.master else (X.q_m, X.v_m, X.W_m, X.W_h))
        for i in other:
            x[i] = self._rest[i]
        self.k += 1


class HapticDeviceAdapter:
    """Skeleton of a real 1-DOF haptic device (fill in with the vendor SDK's calls).

    Units at this boundary are the scenario's: m, m/s, N. Keep every call non-blocking and
    well under the sample period; the site's safety layer (`telepass.realtime.Limits`) refuses
    non-finite readings and bounds the force, but the device's own limits stay on.
    """

    def __init__(self, axis: int = 0, sign: float = 1.0):
        self.axis, self.sign = axis, sign  # which SDK axis is the 1-DOF motion, its direction

    def open(self) -> None:
        # e.g. Force Dimension: dhd.open(); OpenHaptics: hdInitDevice(HD_DEFAULT_DEVICE)
        raise NotImplementedError("HapticDeviceAdapter.open: connect to the device SDK here")

    def close(self) -> None:
        # sdk.set_force(axis, 0.0); sdk.close()
        raise NotImplementedError("HapticDeviceAdapter.close: release the device here")

    def read(self) -> Measurement:
        # q = sign * sdk.get_position()[axis]; v = sign * sdk.get_velocity()[axis] (or nan);
        # F = sign * force sensor reading (or nan if the device has none: then the controller
        # must not use it)
        raise NotImplementedError("HapticDeviceAdapter.read: call the device SDK here")

    def write(self, force: float) -> None:
        # sdk.set_force(axis, sign * force)
        raise NotImplementedError("HapticDeviceAdapter.write: call the device SDK here")

    def advance(self) -> None:
        """Nothing to integrate: the real device moves by itself."""

    def now_ns(self) -> int:
        return monotonic_ns()  # or the SDK's servo clock, if the loop runs in its callback
