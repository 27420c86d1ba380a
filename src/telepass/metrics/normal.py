"""What the 1-DOF run metrics read of a dof > 1 run along the paper wall's normal n.

A dof > 1 run's 1-DOF rows are components along n (`telepass.sim.signals_nd`), so
`telepass.metrics.summary.summarise` reads them as a 1-DOF run whose wall has normal +1; its
scales mu_n, lam_n are those seen along n (`telepass.controllers.per_axis.scales_along`), its
set-point n . x_d (with a position-scale list or matrix P: n . (P x_d) / mu_n, so that mu_n
times it is the set-point in the slave's frame along n), its devices' masses n^T M n, and the
master's force limit the one that
acts along n: the norm limit, else the smallest per-axis limit, else `actuators.max_force`
(the felt-force chatter is filtered after that saturation: along n the per-axis limit is an
approximation when n is not an axis). `net_generated_energy` is recomputed on the vectors by
`telepass.metrics.summary_nd`. (With a frame-rotating P the rows' master components are
along n in the master's frame, so the 1-DOF tracking error mu_n q_m - q_s of those rows is
exact only where P^T n is along n: a scalar, or n an eigenvector of P.)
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


def normal_scales(scenario) -> tuple[float, float]:
    """(mu, lam) of the 1-DOF metrics: the numbers in 1-DOF, else those along n."""
    c = scenario.controller
    if scenario.dof == 1:
        return c.position_scale, c.force_scale
    from telepass.controllers.per_axis import scales_along

    return scales_along(c, scenario.dof, scenario.environment.wall_normal)


def setpoint_along_normal(scenario, n_samples: int) -> np.ndarray:
    """n . x_d at samples k = 0 .. n_samples - 1 (summed x, y, z in that order); with a
    position-scale list or matrix P, n . (P x_d) / mu_n."""
    from telepass.controllers.per_axis import position_scale_matrix
    from telepass.sim.setpoints_nd import trajectory

    x_d, _ = trajectory(scenario.human.setpoint,
                        np.arange(n_samples) / float(scenario.sample_rate), scenario.dof)
    c = scenario.controller
    scaled = isinstance(c.position_scale, list)
    if scaled:
        x_d = x_d @ position_scale_matrix(c, scenario.dof).T
    n = scenario.environment.wall_normal
    along = n[0] * x_d[:, 0]
    for i in range(1, scenario.dof):
        along = along + n[i] * x_d[:, i]
    return along / normal_scales(scenario)[0] if scaled else along
