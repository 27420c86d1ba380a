"""Metrics of one run: contact episodes and damper activity per stiffness segment.

A sample is in contact when q_s < wall_position. A contact episode starts at each sample
where the slave goes from free space into the wall: a stable contact is one episode, a
bouncing slave several. The damper's energy in period k is -F_pas(k) (q_m(k+1) - q_m(k)):
the work the held damper force took out of the master (the integral of d v_m^2).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from telepass.result import Result


def damper_energy_per_sample(result: Result) -> np.ndarray:
    """Energy the damper took out over each period [t_k, t_k+1) (0 for the last sample)."""
    e = np.zeros_like(result.F_pas)
    e[:-1] = -result.F_pas[:-1] * np.diff(result.q_m)
    return e


def contact_starts(in_contact: np.ndarray) -> np.ndarray:
    """Boolean array: True where a contact episode starts."""
    starts = np.zeros_like(in_contact)
    starts[1:] = in_contact[1:] & ~in_contact[:-1]
    starts[:1] = in_contact[:1]
    return starts


def _phase(mask: np.ndarray, energy: np.ndarray, F_pas: np.ndarray, T: float) -> dict[str, float]:
    n = int(mask.sum())
    return {
        "duration": n * T,
        "damper_energy": float(energy[mask].sum()),
        "damper_force_rms": float(np.sqrt(np.mean(F_pas[mask] ** 2))) if n else 0.0,
    }


def run_metrics(result: Result) -> dict[str, Any]:
    """The `metrics.json` RUN dict (see the README) of one result."""
    sc = result.scenario
    T = 1.0 / sc.sample_rate
    q_w = sc.environment.wall_position
    in_contact = result.q_s < q_w
    starts = contact_starts(in_contact)
    energy = damper_energy_per_sample(result)
    segments = []
    bounds = [seg.start for seg in sc.environment.segments[1:]] + [np.inf]
    for seg, end in zip(sc.environment.segments, bounds, strict=True):
        in_seg = (result.t >= seg.start) & (result.t < end)
        penetration = q_w - result.q_s[in_seg & in_contact]
        segments.append({
            "start": seg.start,
            "end": min(end, sc.duration),
            "stiffness": seg.stiffness,
            "contact_episodes": int(starts[in_seg].sum()),
            "max_penetration": float(penetration.max()) if penetration.size else 0.0,
            "free": _phase(in_seg & ~in_contact, energy, result.F_pas, T),
            "contact": _phase(in_seg & in_contact, energy, result.F_pas, T),
        })
    mu = sc.controller.position_scale
    error = (mu * result.q_m - result.q_s)[~in_contact]
    return {
        "segments": segments,
        "energy_balance_min": float(result.H.min()) if result.H.size else 0.0,
        "energy_balance_max": float(result.H.max()) if result.H.size else 0.0,
        "damper_energy": float(energy.sum()),
        "position_tracking_rms": float(np.sqrt(np.mean(error**2))) if error.size else 0.0,
        "diverged": bool(result.diverged),
        "diverged_at": float(result.t[-1] + T) if result.diverged else None,
    }
