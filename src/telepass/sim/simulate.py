"""Scenario -> sites, channel and plant parameters -> compiled loop -> `Result`."""

from __future__ import annotations

import math

import numpy as np

from telepass.config.loading import load_scenario
from telepass.config.presets import resolve
from telepass.config.schema import Scenario
from telepass.errors import ScenarioError
from telepass.sim import coldstart
from telepass.sim.budget import check_run_bytes
from telepass.sim.channel import tables
from telepass.sim.loop import run_sites
from telepass.sim.plant import ABSENT, MAX_WALL_SEGMENTS, MAX_WALLS, Plant, WalledPlant
from telepass.sim.result import Result
from telepass.sim.setpoints import setpoint_parameters, setpoint_table
from telepass.sim.signals import SIGNALS
from telepass.sim.sites import at_rest, initial_state, quantise, site_parameters

# Largest (rate x RK4 step): keeps the plant integration accurate, far inside RK4's stability.
MAX_RATE_STEP = 0.05
MAX_SUBSTEPS = 1000  # walls up to ~1.5e9 N/m on the paper's slave at 1 kHz


def simulate(scenario: Scenario | str, tdpc: str | None = None,
             overrides: list[str] | dict | None = None, override_source: str = "--set"
             ) -> Result:
    """Run one scenario; `tdpc` (a preset name) replaces the scenario's preset; `overrides`
    are applied first (`load_scenario`: they are recorded in the result's provenance)."""
    if overrides or not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, overrides, override_source)
    options = resolve(scenario.tdpc, tdpc)  # refuses an unknown preset
    if scenario.dof > 1:  # the n-DOF run (`telepass.sim.nd`)
        from telepass.sim.nd.build import simulate_nd

        return simulate_nd(scenario, options)
    inputs = site_inputs(scenario, options)  # refuses a run too large, before allocating
    compiled = coldstart.compiled()
    coldstart.announce(compiled)  # after every check, so an error stays one line
    aside = None if compiled else coldstart.compile_metrics_aside()
    out = np.zeros((len(SIGNALS), scenario.n_samples + 1))
    try:
        n_valid = run_sites(*inputs, out)
    finally:
        coldstart.wait(aside)
    result = Result.from_kernel(scenario, options, out, n_valid)
    if not compiled:
        coldstart.mark()
    return result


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
    for w, wall in enumerate(e.walls):  # each further wall on its own (a slot: one at a time)
        segments = wall.schedule()
        i = max(range(len(segments)), key=lambda i: segments[i].stiffness)
        key = f"environment.walls.{w}." + (f"segments.{i}." if wall.segments else "")
        rates[key + "stiffness"] = math.sqrt(segments[i].stiffness / s.mass)
        rates[f"environment.walls.{w}.damping"] = (s.damping + wall.damping) / s.mass
    key = max(rates, key=rates.__getitem__)
    steps = rates[key] / scenario.sample_rate / MAX_RATE_STEP
    if not steps <= MAX_SUBSTEPS:  # also an overflowing (infinite) rate
        raise ScenarioError(f"scenario '{scenario.name}'", key,
                            f"the plant mode of {rates[key]:.4g} rad/s needs {steps:.4g} RK4 "
                            f"steps per sample period (limit {MAX_SUBSTEPS}); lower it or raise "
                            "sample_rate")
    return max(scenario.integrator.substeps, math.ceil(steps))


def run_substeps(scenario: Scenario) -> int:
    """`plant_substeps`, once the run is known to fit in memory (`telepass.sim.budget`)."""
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
    """`received` of the forward and backward channel (`telepass.sim.channel`); empty if ideal."""
    found = tables(scenario)
    if found is None:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    return found[0].received, found[1].received


def site_inputs(scenario: Scenario, options) -> tuple:
    """The arguments of `telepass.sim.loop.run_sites` (all but the output array)."""
    n_sub = run_substeps(scenario)
    master, slave = site_parameters(scenario, options)
    qm0 = quantise(scenario.master.initial_position, master.resolution)
    qs0 = quantise(scenario.slave.initial_position, slave.resolution)
    sp = setpoint_table(scenario.human.setpoint, float(scenario.sample_rate), scenario.n_samples,
                        n_sub)
    return (master, slave, initial_state(qm0), initial_state(qs0), at_rest(qm0), at_rest(qs0),
            plant(scenario), sp, force_noise(scenario), *channel_tables(scenario),
            scenario.n_samples, n_sub)


def plant(scenario: Scenario) -> Plant | WalledPlant:
    """The scenario's devices, operator and environment as the compiled plant step takes them:
    a `WalledPlant` where there are further walls."""
    m, s, h, env = scenario.master, scenario.slave, scenario.human, scenario.environment
    base = Plant(master_mass=m.mass, master_damping=m.damping, slave_mass=s.mass,
                 slave_damping=s.damping, q_m0=m.initial_position, q_s0=s.initial_position,
                 human=np.concatenate([[h.stiffness, h.damping],
                                       setpoint_parameters(h.setpoint)]),
                 wall_position=env.wall_position, wall_damping=env.damping,
                 starts=np.array([seg.start for seg in env.segments]),
                 stiffnesses=np.array([seg.stiffness for seg in env.segments]),
                 wall_sign=env.wall_normal[0])
    if not env.walls:
        return base
    return WalledPlant(*base, **further_walls(env, f"scenario '{scenario.name}'"))


def further_walls(env, source: str = "scenario") -> dict[str, tuple]:
    """The further walls' fields of a `WalledPlant` (1-DOF planes:
    `telepass.config.environment.check_dof` refuses the others); refuses more than it holds
    (`MAX_WALLS` walls of `MAX_WALL_SEGMENTS` segments each)."""
    schedules = [wall.schedule() for wall in env.walls]
    longest = max((len(s) for s in schedules), default=0)
    if len(env.walls) > MAX_WALLS or longest > MAX_WALL_SEGMENTS:
        raise ScenarioError(source, "environment.walls",
                            f"{len(env.walls)} walls, the longest with {longest} stiffness "
                            f"segments; 1-DOF runs take at most {MAX_WALLS} walls of "
                            f"{MAX_WALL_SEGMENTS} segments (two planes make a slot)")
    n = MAX_WALLS * MAX_WALL_SEGMENTS
    fields = {"wall_signs": [1.0] * MAX_WALLS, "wall_offsets": [ABSENT] * MAX_WALLS,
              "wall_dampings": [0.0] * MAX_WALLS, "wall_starts": [math.inf] * n,
              "wall_stiffnesses": [0.0] * n}
    for w, (wall, segments) in enumerate(zip(env.walls, schedules, strict=True)):
        fields["wall_signs"][w] = wall.normal[0]
        fields["wall_offsets"][w] = wall.offset
        fields["wall_dampings"][w] = wall.damping
        for j, seg in enumerate(segments):
            fields["wall_starts"][w * MAX_WALL_SEGMENTS + j] = seg.start
            fields["wall_stiffnesses"][w * MAX_WALL_SEGMENTS + j] = seg.stiffness
    return {name: tuple(float(v) for v in values) for name, values in fields.items()}
