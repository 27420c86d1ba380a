"""Scenario -> sites, channel and plant parameters -> compiled loop -> `Result`."""

from __future__ import annotations

import math

import numpy as np

from telepass.budget import check_run_bytes
from telepass.channel import tables
from telepass.controllers import gain_matrix
from telepass.errors import ScenarioError
from telepass.kernel import SIGNALS, VELOCITY_BACKWARD, VELOCITY_MEASURED
from telepass.loading import load_scenario
from telepass.loop import run_sites
from telepass.result import Result
from telepass.scenario import Scenario
from telepass.setpoints import setpoint_parameters, setpoint_table
from telepass.sites import at_rest, initial_state, quantise, site_parameters
from telepass.tdpc import kernel_parameters, resolve

# Largest (rate x RK4 step): keeps the plant integration accurate, far inside RK4's stability.
MAX_RATE_STEP = 0.05
MAX_SUBSTEPS = 1000  # walls up to ~1.5e9 N/m on the paper's slave at 1 kHz


def simulate(scenario: Scenario | str, tdpc: str | None = None) -> Result:
    """Run one scenario; `tdpc` (a preset name) replaces the scenario's preset."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    options = resolve(scenario.tdpc, tdpc)  # refuses an unknown preset
    inputs = site_inputs(scenario, options)  # refuses a run too large, before allocating
    out = np.zeros((len(SIGNALS), scenario.n_samples + 1))
    n_valid = run_sites(*inputs, out)
    return Result.from_kernel(scenario, options, out, n_valid)


def plant_substeps(scenario: Scenario) -> int:
    """RK4 steps per sample period: at least `integrator.substeps`, more for stiff modes.

    Refuses (ScenarioError naming the key) a mode so fast that it would need more than
    MAX_SUBSTEPS steps per period, rather than integrate it inaccurately or for hours.
    """
    m, s, h, e = scenario.master, scenario.slave, scenario.human, scenario.environment
    stiffest = max(range(len(e.segments)), key=lambda i: e.segments[i].stiffness)
    rates = {
        "human.stiffness": math.sqrt(h.stiffness / m.mass),
        "human.damping": (m.damping + h.damping) / m.mass,
        f"environment.segments.{stiffest}.stiffness":
            math.sqrt(e.segments[stiffest].stiffness / s.mass),
        "environment.damping": (s.damping + e.damping) / s.mass,
    }
    key = max(rates, key=rates.__getitem__)
    steps = rates[key] / scenario.sample_rate / MAX_RATE_STEP
    if not steps <= MAX_SUBSTEPS:  # also an overflowing (infinite) rate
        raise ScenarioError(f"scenario '{scenario.name}'", key,
                            f"the plant mode of {rates[key]:.4g} rad/s needs {steps:.4g} RK4 "
                            f"steps per sample period (limit {MAX_SUBSTEPS}); lower it or raise "
                            "sample_rate")
    return max(scenario.integrator.substeps, math.ceil(steps))


def run_substeps(scenario: Scenario) -> int:
    """`plant_substeps`, once the run is known to fit in memory (`telepass.budget`)."""
    n_sub = plant_substeps(scenario)
    check_run_bytes(scenario, n_sub)
    return n_sub


def force_noise(scenario: Scenario) -> np.ndarray:
    """Noise of the two force sensors (F_h, F_e) at every sample, from the scenario's seed."""
    std = scenario.sensors.force_noise
    if std == 0.0:
        return np.zeros((2, 0))
    return np.random.default_rng(scenario.seed).normal(0.0, std, (2, scenario.n_samples + 1))


def channel_tables(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """`received` of the forward and backward channel (`telepass.channel`); empty if ideal."""
    found = tables(scenario)
    if found is None:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    return found[0].received, found[1].received


def site_inputs(scenario: Scenario, options) -> tuple:
    """The arguments of `telepass.loop.run_sites` (all but the output array)."""
    (dev, q0, human, sp, wall, starts, stiffs, _, _, hardware, noise, _, n, n_sub,
     _) = kernel_inputs(scenario, options)
    master, slave = site_parameters(scenario, options)
    qm0, qs0 = quantise(q0[0], hardware[0]), quantise(q0[1], hardware[0])
    return (master, slave, initial_state(qm0), initial_state(qs0), at_rest(qm0), at_rest(qs0), dev,
            q0, human, sp, wall, starts, stiffs, noise, *channel_tables(scenario), n, n_sub)


def kernel_inputs(scenario: Scenario, options) -> tuple:
    """The flat plant, controller and sensor numbers of a run (`site_inputs` takes its plant
    part; the fused reference kernel in tests/ takes them all)."""
    m, s, h, env = scenario.master, scenario.slave, scenario.human, scenario.environment
    n_sub = run_substeps(scenario)
    velocity = VELOCITY_MEASURED if scenario.sensors.velocity == "measured" else VELOCITY_BACKWARD
    return (
        np.array([m.mass, m.damping, s.mass, s.damping]),
        np.array([m.initial_position, s.initial_position]),
        np.concatenate([[h.stiffness, h.damping], setpoint_parameters(h.setpoint)]),
        setpoint_table(h.setpoint, float(scenario.sample_rate), scenario.n_samples, n_sub),
        np.array([env.wall_position, env.damping]),
        np.array([seg.start for seg in env.segments]),
        np.array([seg.stiffness for seg in env.segments]),
        gain_matrix(scenario.controller),
        kernel_parameters(options, scenario),
        np.array([scenario.sensors.position_resolution, scenario.sensors.force_bias,
                  scenario.actuators.max_force or np.inf]),
        force_noise(scenario),
        float(scenario.sample_rate),
        scenario.n_samples,
        n_sub,
        velocity,
    )
