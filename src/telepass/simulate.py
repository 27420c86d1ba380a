"""Scenario -> flat kernel parameters -> compiled loop -> `Result`."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from telepass.controllers import gain_matrix
from telepass.errors import ScenarioError
from telepass.kernel import SIGNALS, VELOCITY_BACKWARD, VELOCITY_MEASURED, run_kernel
from telepass.loading import load_scenario
from telepass.models import setpoint
from telepass.result import Result
from telepass.scenario import PRESET_NAMES, ConstantSetpoint, Scenario, SineSetpoint
from telepass.tdpc import kernel_parameters, resolve

# Largest (rate x RK4 step): keeps the plant integration accurate, far inside RK4's stability.
MAX_RATE_STEP = 0.05


def simulate(scenario: Scenario | str, tdpc: str | None = None) -> Result:
    """Run one scenario; `tdpc` (a preset name) replaces the scenario's preset."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if tdpc is not None and tdpc not in PRESET_NAMES:
        raise ScenarioError("--tdpc", None, f"unknown preset {tdpc!r} (presets: "
                            f"{', '.join(PRESET_NAMES)})")
    options = resolve(scenario.tdpc, tdpc)
    n = scenario.n_samples
    out = np.zeros((len(SIGNALS), n + 1))
    n_valid = run_kernel(*kernel_inputs(scenario, options), out)
    return Result.from_kernel(scenario, options, out, n_valid)


def plant_substeps(scenario: Scenario) -> int:
    """RK4 steps per sample period: at least `integrator.substeps`, more for stiff modes."""
    m, s, h, e = scenario.master, scenario.slave, scenario.human, scenario.environment
    k_max = max(seg.stiffness for seg in e.segments)
    rate = max(
        math.sqrt(h.stiffness / m.mass), (m.damping + h.damping) / m.mass,
        math.sqrt(k_max / s.mass), (s.damping + e.damping) / s.mass,
    )
    needed = math.ceil(rate / scenario.sample_rate / MAX_RATE_STEP)
    return max(scenario.integrator.substeps, needed)


@lru_cache(maxsize=16)
def _setpoint_table(sp: SineSetpoint | ConstantSetpoint, sample_rate: float, n_samples: int,
                    n_sub: int) -> np.ndarray:
    """Set-point and rate at every half RK4 step, shared by the runs that agree on them.

    Cached: the kernel only reads it, and a sweep would otherwise spend most of its Python
    time recomputing the same sines.
    """
    stage_times = np.arange(n_samples * 2 * n_sub + 1) / (2 * n_sub * sample_rate)
    return setpoint(sp, stage_times)


def kernel_inputs(scenario: Scenario, options) -> tuple:
    """The flat arguments of `run_kernel` (all but the output array)."""
    m, s, h, env = scenario.master, scenario.slave, scenario.human, scenario.environment
    n_sub = plant_substeps(scenario)
    velocity = VELOCITY_MEASURED if scenario.sensors.velocity == "measured" else VELOCITY_BACKWARD
    return (
        np.array([m.mass, m.damping, s.mass, s.damping]),
        np.array([m.initial_position, s.initial_position]),
        np.array([h.stiffness, h.damping]),
        _setpoint_table(h.setpoint, float(scenario.sample_rate), scenario.n_samples, n_sub),
        np.array([env.wall_position, env.damping]),
        np.array([seg.start for seg in env.segments]),
        np.array([seg.stiffness for seg in env.segments]),
        gain_matrix(scenario.controller),
        kernel_parameters(options, scenario.controller),
        float(scenario.sample_rate),
        scenario.n_samples,
        n_sub,
        velocity,
    )
