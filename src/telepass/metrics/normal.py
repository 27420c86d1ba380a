"""What the 1-DOF run metrics read of a dof > 1 run along the paper wall's normal n.

A dof > 1 run's 1-DOF rows are components along n (`telepass.sim.signals_nd`), so
`telepass.metrics.summary.summarise` reads them as a 1-DOF run whose wall has normal +1; its
set-point is n . x_d, its devices' masses n^T M n, and the master's force limit the one that
acts along n: the norm limit, else the smallest per-axis limit, else `actuators.max_force`
(the felt-force chatter is filtered after that saturation: along n the per-axis limit is an
approximation when n is not an axis). `net_generated_energy` is recomputed on the vectors by
`telepass.metrics.summary_nd`.
"""

from __future__ import annotations

import math

import numpy as np

from telepass.config.devices import device_axes


def normal_parameters(scenario) -> tuple[tuple[float, float], float, float]:
    """((n^T M_m n, n^T M_s n), the master's force limit along n (N, inf: none), the wall
    sign 1.0) for `telepass.metrics.summary.SummaryParams`."""
    n = np.asarray(scenario.environment.wall_normal, dtype=float)
    masses = tuple(float(n @ device_axes(scenario, site).inertia @ n)
                   for site in ("master", "slave"))
    axes = device_axes(scenario, "master")
    limit = axes.max_force_norm
    if limit is None and axes.max_force is not None:
        limit = float(axes.max_force.min())
    if limit is None:
        limit = scenario.actuators.max_force
    return masses, math.inf if limit is None else float(limit), 1.0


def setpoint_along_normal(scenario, n_samples: int) -> np.ndarray:
    """n . x_d at samples k = 0 .. n_samples - 1 (summed x, y, z in that order)."""
    from telepass.sim.setpoints_nd import trajectory

    x_d, _ = trajectory(scenario.human.setpoint,
                        np.arange(n_samples) / float(scenario.sample_rate), scenario.dof)
    n = scenario.environment.wall_normal
    along = n[0] * x_d[:, 0]
    for i in range(1, scenario.dof):
        along = along + n[i] * x_d[:, i]
    return along
