"""Per-axis and norm metrics of a dof > 1 run: its vectors read axis by axis and as vectors.

A dof > 1 `Result` keeps the 1-DOF rows (each vector as its component along the paper wall's
normal, `telepass.sim.signals_nd`), so every run-level metric keeps its name; these add, from
the per-axis rows `q_m_x`, `q_m_y`, ...:

- `axes`: per axis (`x`, `y`, `z` up to `dof`) the peak |q_m_i| and |q_s_i|, the RMS position
  error (mu q_m - q_s)_i over the whole run (the 1-DOF `position_tracking_rms` is free space
  only), the RMS and peak |F_e_i|, and the peak |F_m_i| and |F_s_i| (the
  commands before saturation, as the rows hold them);
- `norm`: the same on vectors (the Euclidean norm per sample): the peak and RMS of
  |mu q_m - q_s|, the peaks of |F_e|, |F_h|, |F_m|, |F_s|, and the path lengths of master
  (its own frame) and slave, the sums of |q(k+1) - q(k)|.

mu is `controller.position_scale` as the matrix P of `telepass.controllers.gains_nd` (a
number: mu I; a list: diagonal; a matrix as given), the ideal q_s = P q_m. Non-finite values
(a run that overflowed before it was caught) are null.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from telepass.sim.signals_nd import AXES, axis_name

# metric -> unit, for `telepass.metrics.summary.UNITS` (by the last part of a dotted name)
UNITS = {"q_m_peak": "m", "q_s_peak": "m", "F_e_rms": "N", "F_e_peak": "N", "F_m_peak": "N",
         "F_s_peak": "N", "F_h_peak": "N", "position_error_peak": "m", "position_error_rms": "m",
         "master_path_length": "m", "slave_path_length": "m"}


def vector(series: Mapping[str, np.ndarray], name: str, dof: int) -> np.ndarray:
    """(samples, dof): the per-axis rows of vector signal `name` side by side."""
    return np.stack([series[axis_name(name, i)] for i in range(dof)], axis=1)


def position_scale(scenario) -> np.ndarray:
    """mu as a dof x dof matrix P, master frame to slave frame
    (`telepass.controllers.per_axis.position_scale_matrix`)."""
    from telepass.controllers.per_axis import position_scale_matrix

    return position_scale_matrix(scenario.controller, scenario.dof)


def scaled_master(scenario, series: Mapping[str, np.ndarray]) -> np.ndarray:
    """mu q_m, (samples, dof): the master's position in the slave's frame."""
    return vector(series, "q_m", scenario.dof) @ position_scale(scenario).T


def _number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _peak(x: np.ndarray) -> float | None:
    return _number(np.abs(x).max()) if x.size else 0.0


def _rms(x: np.ndarray) -> float | None:
    return _number(math.sqrt(np.mean(x * x))) if x.size else 0.0


def _norms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(a * a, axis=1))


def axis_metrics(scenario, series: Mapping[str, np.ndarray]) -> dict[str, dict[str, Any]]:
    """`metrics["axes"]`: {axis: {q_m_peak, q_s_peak, position_error_rms, F_e_rms,
    F_e_peak, F_m_peak, F_s_peak}} (m, N) for the axes of `dof`."""
    error = scaled_master(scenario, series) - vector(series, "q_s", scenario.dof)
    found = {}
    for i in range(scenario.dof):
        def row(name: str, i: int = i) -> np.ndarray:
            return series[axis_name(name, i)]

        found[AXES[i]] = {"q_m_peak": _peak(row("q_m")), "q_s_peak": _peak(row("q_s")),
                          "position_error_rms": _rms(error[:, i]),
                          "F_e_rms": _rms(row("F_e")), "F_e_peak": _peak(row("F_e")),
                          "F_m_peak": _peak(row("F_m")), "F_s_peak": _peak(row("F_s"))}
    return found


def norm_metrics(scenario, series: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """`metrics["norm"]`: {position_error_peak, position_error_rms (of |mu q_m - q_s|),
    F_e_peak, F_h_peak, F_m_peak, F_s_peak, master_path_length, slave_path_length} (m, N)."""
    dof = scenario.dof
    error = _norms(scaled_master(scenario, series) - vector(series, "q_s", dof))
    found: dict[str, Any] = {"position_error_peak": _peak(error),
                             "position_error_rms": _rms(error)}
    for name in ("F_e", "F_h", "F_m", "F_s"):
        found[f"{name}_peak"] = _peak(_norms(vector(series, name, dof)))
    for site, name in (("master", "q_m"), ("slave", "q_s")):
        steps = _norms(np.diff(vector(series, name, dof), axis=0))
        found[f"{site}_path_length"] = _number(steps.sum())
    return found
