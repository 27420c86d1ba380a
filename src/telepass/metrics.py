"""Metrics of one run: contact episodes and damper activity per stiffness segment.

A sample is in contact when q_s < wall_position. A contact episode starts at each sample
where the slave goes from free space into the wall: a stable contact is one episode, a
bouncing slave several. The dampers' energy in period k is -F_pas(k) (q_m(k+1) - q_m(k))
- F_pas_s(k) (q_s(k+1) - q_s(k)): the work the held damper forces took out of the devices
(the integral of d v^2); the damper force RMS is that of sqrt(F_pas^2 + F_pas_s^2).

`summarise` is compiled so a batched sweep computes the same numbers next to the kernel, without
keeping time series; `metrics_dict` turns its row into the `metrics.json` RUN dict.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from telepass.kernel import F_PAS, F_PAS_S, H_ROW, Q_M, Q_S
from telepass.scenario import Scenario

# Row layout: the whole-run figures, then SEGMENT_FIELDS for each segment.
RUN_FIELDS = ("energy_balance_min", "energy_balance_max", "damper_energy",
              "position_tracking_rms", "diverged", "diverged_at")
SEGMENT_FIELDS = ("contact_episodes", "max_penetration", "free.duration", "free.damper_energy",
                  "free.damper_force_rms", "contact.duration", "contact.damper_energy",
                  "contact.damper_force_rms")
_N_RUN, _N_SEG = len(RUN_FIELDS), len(SEGMENT_FIELDS)
# Unit of each metric, by the last part of its (flattened) name.
UNITS = {"duration": "s", "damper_energy": "J", "damper_force_rms": "N", "max_penetration": "m",
         "position_tracking_rms": "m", "energy_balance_min": "J", "energy_balance_max": "J",
         "diverged_at": "s", "start": "s", "end": "s", "stiffness": "N/m",
         "contact_episodes": "1", "diverged": "1"}


def metric_unit(name: str) -> str:
    """The unit of a flattened metric name such as `segments.1.free.damper_energy`."""
    return UNITS[name.rsplit(".", 1)[-1]]


def row_length(n_segments: int) -> int:
    return _N_RUN + _N_SEG * n_segments


@njit(cache=True, nogil=True)
def summarise(out, n_valid, n_total, sample_rate, q_w, starts, mu, row):
    """Fill `row` (see RUN_FIELDS / SEGMENT_FIELDS) from the kernel's `out[:, :n_valid]`."""
    n_seg = starts.shape[0]
    row[:] = 0.0
    H_min, H_max = math.inf, -math.inf
    err2, n_free = 0.0, 0
    seg = 0
    force2 = np.zeros((n_seg, 2))  # sum of F_pas^2 in free space / contact, per segment
    count = np.zeros((n_seg, 2))
    was_in_contact = False
    for k in range(n_valid):
        t = k / sample_rate
        while seg + 1 < n_seg and starts[seg + 1] <= t:
            seg += 1
        base = _N_RUN + _N_SEG * seg
        q_s = out[Q_S, k]
        in_contact = q_s < q_w
        F_pas, F_pas_s = out[F_PAS, k], out[F_PAS_S, k]
        energy = 0.0
        if k + 1 < n_valid:
            energy = (-F_pas * (out[Q_M, k + 1] - out[Q_M, k])
                      - F_pas_s * (out[Q_S, k + 1] - out[Q_S, k]))
        phase = 1 if in_contact else 0
        if in_contact:
            if k == 0 or not was_in_contact:
                row[base] += 1.0
            row[base + 1] = max(row[base + 1], q_w - q_s)
        else:
            e = mu * out[Q_M, k] - q_s
            err2 += e * e
            n_free += 1
        row[base + 3 + 3 * phase] += energy
        force2[seg, phase] += F_pas * F_pas + F_pas_s * F_pas_s
        count[seg, phase] += 1.0
        row[2] += energy
        H_min = min(H_min, out[H_ROW, k])
        H_max = max(H_max, out[H_ROW, k])
        was_in_contact = in_contact
    for s in range(n_seg):
        base = _N_RUN + _N_SEG * s
        for phase in range(2):
            row[base + 2 + 3 * phase] = count[s, phase] / sample_rate
            if count[s, phase] > 0:
                row[base + 4 + 3 * phase] = math.sqrt(force2[s, phase] / count[s, phase])
    row[0] = H_min if n_valid else 0.0
    row[1] = H_max if n_valid else 0.0
    row[3] = math.sqrt(err2 / n_free) if n_free else 0.0
    row[4] = 1.0 if n_valid < n_total else 0.0
    row[5] = n_valid / sample_rate if n_valid < n_total else math.nan


def metrics_dict(row: np.ndarray, scenario: Scenario) -> dict[str, Any]:
    """The `metrics.json` RUN dict (see the README) from a `summarise` row."""
    run = dict(zip(RUN_FIELDS, row[:_N_RUN].tolist(), strict=True))
    run["diverged"] = bool(run["diverged"])
    run["diverged_at"] = run["diverged_at"] if run["diverged"] else None
    env = scenario.environment
    ends = [seg.start for seg in env.segments[1:]] + [scenario.duration]
    segments = []
    for i, (seg, end) in enumerate(zip(env.segments, ends, strict=True)):
        values = row[_N_RUN + _N_SEG * i: _N_RUN + _N_SEG * (i + 1)].tolist()
        entry: dict[str, Any] = {"start": seg.start, "end": min(end, scenario.duration),
                                 "stiffness": seg.stiffness}
        for name, value in zip(SEGMENT_FIELDS, values, strict=True):
            phase, _, field = name.rpartition(".")
            (entry.setdefault(phase, {}) if phase else entry)[field] = value
        entry["contact_episodes"] = int(entry["contact_episodes"])
        segments.append(entry)
    return {"segments": segments, **run}


def kernel_metrics(scenario: Scenario, out: np.ndarray, n_valid: int) -> dict[str, Any]:
    """Metrics of one kernel output (`out` as filled by `run_kernel`)."""
    row = np.empty(row_length(len(scenario.environment.segments)))
    summarise(out, n_valid, out.shape[1], float(scenario.sample_rate),
              scenario.environment.wall_position,
              np.array([seg.start for seg in scenario.environment.segments]),
              scenario.controller.position_scale, row)
    return metrics_dict(row, scenario)


def flatten(metrics: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Dotted names for a nested metrics dict: `segments.1.contact_episodes`, ..."""
    flat: dict[str, Any] = {}
    items = enumerate(metrics) if isinstance(metrics, list) else metrics.items()
    for key, value in items:
        name = f"{prefix}{key}"
        if isinstance(value, dict | list):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat
