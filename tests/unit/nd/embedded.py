"""dof = 3 Results built from a real 1-DOF run embedded along a direction d.

A run along d with isotropic devices, a wall of normal d and a set-point along d is the 1-DOF
run with every vector d times its 1-DOF value (q_m = d q_m^1D, ...): the devices, the
controller and the wall act along d alone. Until the n-DOF kernel runs, these stand in for
its Results; the 1-DOF rows (components along the wall normal) are the 1-DOF run's own.
"""

from __future__ import annotations

import numpy as np

from telepass.config.loading import load_scenario
from telepass.metrics.summary_nd import kernel_metrics_nd
from telepass.sim.result import Result
from telepass.sim.signals_nd import VECTOR, axis_name, signal_names
from telepass.sim.simulate import simulate


def nd_sets(direction, dof: int = 3) -> list[str]:
    """The `--set` values that put the paper's wall normal and set-point along `direction`."""
    d = [float(x) for x in direction]
    return [f"dof={dof}", f"environment.wall_normal={d}", f"human.setpoint.direction={d}"]


def embed(run: Result, direction, sets: tuple[str, ...] = (), scenario=None) -> Result:
    """The dof = len(direction) Result of the 1-DOF `run` along the unit `direction`."""
    d = np.asarray(direction, dtype=float)
    dof = len(d)
    sc = scenario or load_scenario("paper", [*sets, *nd_sets(d, dof)])
    series = dict(run.series)
    for name in VECTOR:
        for i in range(dof):
            series[axis_name(name, i)] = d[i] * run.series[name]
    names = signal_names(dof)
    out = np.stack([series[name] for name in names])
    return Result(scenario=sc, tdpc=run.tdpc, t=run.t, series=series, diverged=run.diverged,
                  metrics=kernel_metrics_nd(sc, out, names, out.shape[1], run.tdpc.preset))


def paper_run(*sets: str, preset: str | None = None) -> Result:
    return simulate(load_scenario("paper", list(sets)), preset)
