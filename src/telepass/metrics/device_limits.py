"""Where a run went beyond what its devices can do: force limits and workspaces, per site.

A device's limits are its own keys or its model's (`telepass.config.devices`); a run that
exceeds one is reported (metrics.json `device_limits`), never refused. The actuator saturates
at `site_max_force`; what is compared with the limit is the force commanded before that,
F_m + F_pas at the master and F_s + F_pas_s at the slave. The workspace is centred on the
device's origin (q = 0).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from telepass.config.devices import SITES, device_axes, site_max_force
from telepass.metrics.axes import vector

# per site: (position, commanded force terms) in `telepass.sim.signals`
SIGNALS = {"master": ("q_m", ("F_m", "F_pas")), "slave": ("q_s", ("F_s", "F_pas_s"))}


def peak(x: np.ndarray) -> float:
    finite = np.abs(x[np.isfinite(x)])
    return float(finite.max()) if finite.size else 0.0


def device_limits(scenario, series: Mapping[str, np.ndarray]) -> dict[str, Any] | None:
    """`{master: {...}, slave: {...}}` of a run's `series` for the devices that state a limit
    (None when neither does): `device_limits_1dof`, or with dof > 1 `device_limits_nd`."""
    if scenario.dof > 1:
        return device_limits_nd(scenario, series)
    return device_limits_1dof(scenario, series)


def device_limits_1dof(scenario, series: Mapping[str, np.ndarray]) -> dict[str, Any] | None:
    """`{master: {...}, slave: {...}}` of a 1-DOF run's `series` (the `Result` arrays), for
    the devices that state a limit (None when neither does). Per site: `model`; `max_force`
    `{limit (N), actuator_limit (N, where the actuator saturates; null: nowhere),
    peak_command (N), saturated_fraction (of the samples), exceeded}`; `workspace`
    `{limit (m, the radius or the box's half-width), peak_excursion (m, largest |q|), exceeded}`.
    """
    found: dict[str, Any] = {}
    for site in SITES:
        axes = device_axes(scenario, site)
        position, terms = SIGNALS[site]
        entry: dict[str, Any] = {}
        if axes.model is not None:
            entry["model"] = getattr(scenario, site).model
        force = axes.max_force_norm if axes.max_force is None else float(axes.max_force[0])
        if force is not None:
            command = series[terms[0]] + series[terms[1]]
            top = peak(command)
            over = np.abs(command) > force
            entry["max_force"] = {"limit": force,
                                  "actuator_limit": site_max_force(scenario, site),
                                  "peak_command": top,
                                  "saturated_fraction": float(over.mean()) if over.size else 0.0,
                                  "exceeded": top > force}
        room = axes.workspace_radius if axes.workspace_box is None else float(
            axes.workspace_box[0])
        if room is not None:
            excursion = peak(series[position])
            entry["workspace"] = {"limit": room, "peak_excursion": excursion,
                                  "exceeded": excursion > room}
        if entry:
            found[site] = entry
    return found or None


def _exceeding(command: np.ndarray, limit, peaks) -> dict[str, Any]:
    """{limit, peak_command, saturated_fraction, exceeded} of `command` (samples, or samples x
    axes against a limit per axis) whose peak is `peaks`."""
    over = np.abs(command) > limit
    if over.ndim == 2:
        over = over.any(axis=1)
    exceeded = bool(np.any(np.asarray(peaks) > limit))
    return {"limit": limit if np.ndim(limit) == 0 else [float(x) for x in limit],
            "peak_command": peaks, "saturated_fraction": float(over.mean()) if over.size else 0.0,
            "exceeded": exceeded}


def device_limits_nd(scenario, series: Mapping[str, np.ndarray]) -> dict[str, Any] | None:
    """`device_limits` of a dof > 1 run, from its per-axis rows. Per site: `model`;
    `max_force` (a limit per axis: `limit`, `peak_command` as lists per axis, the fraction of
    samples where any axis is over its limit, `exceeded`) and `max_force_norm` (the same on
    |F|, N), the command F + F_pas before saturation; `workspace`: a radius against the
    largest |q|, or a box against the largest |q_i| per axis (lists), m."""
    dof = scenario.dof
    found: dict[str, Any] = {}
    for site in SITES:
        axes = device_axes(scenario, site)
        position, (force, damper) = SIGNALS[site]
        entry: dict[str, Any] = {}
        if axes.model is not None:
            entry["model"] = getattr(scenario, site).model
        command = vector(series, force, dof) + vector(series, damper, dof)
        if axes.max_force is not None:
            entry["max_force"] = _exceeding(command, axes.max_force,
                                            [peak(command[:, i]) for i in range(dof)])
        if axes.max_force_norm is not None:
            norm = np.sqrt(np.sum(command * command, axis=1))
            entry["max_force_norm"] = _exceeding(norm, axes.max_force_norm, peak(norm))
        q = vector(series, position, dof)
        if axes.workspace_radius is not None:
            excursion = peak(np.sqrt(np.sum(q * q, axis=1)))
            entry["workspace"] = {"limit": axes.workspace_radius, "peak_excursion": excursion,
                                  "exceeded": excursion > axes.workspace_radius}
        elif axes.workspace_box is not None:
            excursion = [peak(q[:, i]) for i in range(dof)]
            entry["workspace"] = {"limit": [float(x) for x in axes.workspace_box],
                                  "peak_excursion": excursion,
                                  "exceeded": bool(np.any(excursion > axes.workspace_box))}
        if entry:
            found[site] = entry
    return found or None
