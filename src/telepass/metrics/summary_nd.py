"""Metrics of a dof > 1 run: the 1-DOF RUN dict along the wall's normal, with axes, norm, walls.

`kernel_metrics_nd` is `telepass.metrics.summary.kernel_metrics` on the run's 1-DOF rows (the
components along the paper wall's normal: every run-level metric keeps its name and stays a
number), with:

- `damper_energy` on the vectors (`vector_damper_energy`);
- `net_generated_energy` on the vectors: the plant's identity of
  `telepass.metrics.energy` with each device's kinetic energy 1/2 v^T M v (the 1-DOF rows hold
  only the normal velocity), passed to the same compiled function as a speed
  sqrt(v^T M v / M_ref), M_ref = M_11 (for an isotropic device |v| itself, so a run along one
  axis gives the 1-DOF number bit for bit);
- `axes` and `norm` (`telepass.metrics.axes`);
- `walls`: every `[[environment.walls]]` entry's contacts (`telepass.metrics.contact_nd`): the
  1-DOF fields (key, press count, worst verdict, rebounds, presses, each with the segment it
  began in) plus its `type`, `peak_force` (N, the largest normal force it put on the slave)
  and `max_penetration` (m).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from telepass.config.devices import device_axes
from telepass.metrics.axes import axis_metrics, norm_metrics, vector
from telepass.metrics.contact_nd import wall_presses, wall_traces
from telepass.metrics.energy import net_generated_energy
from telepass.metrics.summary import kernel_metrics, wall_dict


def speed_for_energy(scenario, site: str, v: np.ndarray) -> tuple[np.ndarray, float]:
    """(sqrt(v^T M v / M_ref) per sample, M_ref): the speed whose 1/2 M_ref s^2 is the
    device's kinetic energy (`v`: samples x dof)."""
    M = device_axes(scenario, site).inertia
    ref = float(M[0, 0])
    if np.array_equal(M, ref * np.eye(M.shape[0])):
        return np.sqrt(np.sum(v * v, axis=1)), ref
    return np.sqrt(np.einsum("ki,ij,kj->k", v, M, v) / ref), ref


def vector_net_generated_energy(scenario, series: Mapping[str, np.ndarray],
                                preset: str | None) -> float:
    """`net_generated_energy` (J) with the devices' full kinetic energies."""
    from telepass.config.presets import energy_scale, plant_credits, resolve

    options = resolve(scenario.tdpc, preset)
    s_m, M_m = speed_for_energy(scenario, "master", vector(series, "v_m", scenario.dof))
    s_s, M_s = speed_for_energy(scenario, "slave", vector(series, "v_s", scenario.dof))
    return net_generated_energy(series["W_m"], series["W_s"], series["W_h"], series["W_e"],
                                s_m, s_s, len(s_m), M_m, M_s, energy_scale(options, scenario),
                                *plant_credits(options))


def walls_dicts(scenario, series: Mapping[str, np.ndarray], n_total: int) -> list[dict]:
    """`metrics["walls"]` of a dof > 1 run (the module docstring's fields)."""
    from telepass.sim.setpoints_nd import trajectory

    n_valid = len(series["q_s"])
    x_d = trajectory(scenario.human.setpoint, np.arange(n_valid) / float(scenario.sample_rate),
                     scenario.dof)[0]
    walls = []
    for trace in wall_traces(scenario, series):
        if trace.key == "environment":
            continue  # the paper wall: `segments`
        table = wall_presses(scenario, series, trace, x_d, n_total)
        walls.append(wall_dict(
            trace.key, table, scenario.sample_rate, type=trace.type,
            peak_force=float(trace.force.max()) if n_valid else 0.0,
            max_penetration=float(max(trace.d.max(), 0.0)) if n_valid else 0.0))
    return walls


def vector_damper_energy(scenario, series: Mapping[str, np.ndarray]) -> float:
    """The passivity controllers' work on the devices, J: sum over k of
    -F_pas(k) . (q_m(k+1) - q_m(k)) - F_pas_s(k) . (q_s(k+1) - q_s(k)), the 1-DOF metric's
    sum on the vectors (the rows along the normal see only the normal components: on a tilted
    wall 9.6 mJ of a real 26.6 mJ, review of issue 24). The per-phase damper metrics of the
    segments stay those of the rows along the normal."""
    n = scenario.dof
    work = [np.sum(vector(series, pas, n)[:-1] * np.diff(vector(series, q, n), axis=0), axis=1)
            for pas, q in (("F_pas", "q_m"), ("F_pas_s", "q_s"))]
    if len(work[0]) == 0:
        return 0.0
    # summed sample by sample as the 1-DOF metric is: a run along one axis gives its bits
    return float(np.cumsum(-work[0] - work[1])[-1])


def nd_metrics(scenario, series: Mapping[str, np.ndarray], n_total: int,
               preset: str | None = None) -> dict[str, Any]:
    """What a dof > 1 run adds to (or corrects in) the 1-DOF RUN dict: `net_generated_energy`,
    `axes`, `norm` and, with further walls, `walls`. `n_total`: the samples the run was to
    have (more than in `series`: it diverged)."""
    generated = vector_net_generated_energy(scenario, series, preset)
    found: dict[str, Any] = {
        "net_generated_energy": generated if math.isfinite(generated) else None,
        "damper_energy": vector_damper_energy(scenario, series),
        "axes": axis_metrics(scenario, series), "norm": norm_metrics(scenario, series)}
    if scenario.environment.walls:
        found["walls"] = walls_dicts(scenario, series, n_total)
    return found


def kernel_metrics_nd(scenario, out: np.ndarray, names: tuple[str, ...], n_valid: int,
                      preset: str | None = None) -> dict[str, Any]:
    """Metrics of one dof > 1 kernel output `out` (rows `names`,
    `telepass.sim.signals_nd.signal_names`, the 1-DOF `SIGNALS` first)."""
    metrics = kernel_metrics(scenario, out, n_valid, preset)
    series = {name: out[i, :n_valid] for i, name in enumerate(names)}
    metrics.update(nd_metrics(scenario, series, out.shape[1], preset))
    return metrics
