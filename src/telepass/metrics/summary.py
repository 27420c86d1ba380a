"""Metrics of one run: contact verdicts, damper activity and transparency per segment and phase.

A sample is in contact when n q_s < wall_position, n the wall's normal (+1: q_s < wall_position;
never without a wall); presses, rebounds and
verdicts are defined in `telepass.metrics.contact`, operator presses, excursions and the
runaway verdict in `telepass.metrics.intent`. `contact_episodes` stays the raw count of entries
into the wall. Per segment and phase (free space, contact):

- damper energy: in period k, -F_pas(k) (q_m(k+1) - q_m(k)) - F_pas_s(k) (q_s(k+1) - q_s(k)),
  the work the held damper forces took out of the devices (the integral of d v^2); damper
  force RMS: that of sqrt(F_pas^2 + F_pas_s^2);
- transparency against the ideal of eq. (13): position tracking error mu q_m - q_s (RMS),
  force tracking error of the force felt by the operator, -F_h, against lam F_e (RMS), and the
  damper's share of the force felt, RMS(F_pas) / RMS(F_h) (the master damper acts on the
  operator's hand; null when no force is felt);
- in contact, the stiffness the operator feels, -(slope of -F_h against q_m) by least squares
  over the segment's contact samples, beside the wall's scaled stiffness mu lam K_e that an
  ideal chain would display (eq. 13); null, with the reason, where the fit is negative;
- the position drift mu q_m(t - d) - q_s against the master one forward delay ago (RMS), and
  the chatter of the master actuator's force (`telepass.metrics.felt`).

Per run, beside the observers' figures, the plant's `net_generated_energy`
(`telepass.metrics.energy`).

`summarise` is compiled so a batched sweep computes the same numbers next to the kernel,
without keeping time series; `metrics_dict` turns its row (and the press table) into the
`metrics.json` RUN dict, with null for undefined or non-finite values.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from telepass.config.schema import Scenario
from telepass.metrics.axes import UNITS as AXES_UNITS
from telepass.metrics.contact import (
    DIVERGED,
    P_MAX_REBOUND,
    P_REBOUNDS,
    P_SEG,
    P_VERDICT,
    PRESS_FIELDS,
    RUNAWAY,
    UNREACHED,
    VERDICTS,
    ContactParams,
    contact_parameters,
    described_stiffness,
    felt_stiffness,
    fit_add,
    further_wall_presses,
    press_table,
)
from telepass.metrics.energy import net_generated_energy
from telepass.metrics.felt import FELT_HF_HZ, highpass_coefficients, highpass_step
from telepass.metrics.intent import (
    growing_swings,
    operator_presses,
    outside,
    runaway_margin,
    segment_of,
)
from telepass.metrics.normal import normal_parameters, normal_scales, setpoint_along_normal
from telepass.sim.channel import statistics as channel_statistics
from telepass.sim.jit import JIT
from telepass.sim.records import columns, reader, to_row, width
from telepass.sim.signals import (
    F_E,
    F_H,
    F_M,
    F_PAS,
    F_PAS_S,
    H_ROW,
    MARGIN_M,
    MARGIN_S,
    OPERATOR_ENERGY,
    Q_M,
    Q_S,
    TANK_M,
    TANK_S,
    UNPAID_M,
    UNPAID_S,
    V_M,
    V_S,
    W_E,
    W_H,
    W_M,
    W_S,
)
from telepass.sim.sites import saturate

# Row layout: the whole-run figures, then SEGMENT_FIELDS for each segment.
RUN_FIELDS = ("energy_balance_min", "energy_balance_max", "damper_energy",
              "position_tracking_rms", "diverged", "diverged_at", "passivity_margin_min",
              "unpaid_energy.master", "unpaid_energy.slave", "position_drift_rms",
              "position_drift_final", "net_generated_energy")
PHASE_FIELDS = ("duration", "damper_energy", "damper_force_rms", "position_tracking_rms",
                "felt_force_rms", "force_tracking_rms", "damper_share", "position_drift_rms",
                "felt_force_step_rms", "felt_force_step_max", "felt_force_hf_rms")
SEGMENT_FIELDS = ("verdict", "press_count", "rebounds", "max_rebound", "contact_episodes",
                  "max_penetration", "operator_presses", "missed_presses", "master_excursion",
                  "slave_excursion", *(f"free.{f}" for f in PHASE_FIELDS),
                  *(f"contact.{f}" for f in PHASE_FIELDS), "contact.felt_stiffness")
_N_RUN, _N_SEG, _N_PHASE = len(RUN_FIELDS), len(SEGMENT_FIELDS), len(PHASE_FIELDS)
# Columns by name ("." as "_"): RUN.diverged_at; a segment's at _N_RUN + _N_SEG * i + SEG.x;
# a phase's at its segment's SEG.free_duration (or SEG.contact_duration) + PHASE.x.
RUN, SEG, PHASE = (columns(RUN_FIELDS, "RunColumns"), columns(SEGMENT_FIELDS, "SegmentColumns"),
                   columns(PHASE_FIELDS, "PhaseColumns"))
# Fields whose NaN means "undefined here", not an overflow.
OPTIONAL = {"diverged_at", "damper_share", "felt_stiffness", "rebound_ratio", "restitution",
            "impact_ratio", "scaled_wall_stiffness", "operator_presses", "missed_presses",
            "master_excursion", "slave_excursion", "felt_force_step_rms", "felt_force_step_max",
            "felt_force_hf_rms"}
# Unit of each metric, by the last part of its (flattened) name.
UNITS = {"duration": "s", "damper_energy": "J", "damper_force_rms": "N", "max_penetration": "m",
         "position_tracking_rms": "m", "force_tracking_rms": "N", "damper_share": "1",
         "felt_force_rms": "N", "felt_stiffness": "N/m", "scaled_wall_stiffness": "N/m",
         "rebound_ratio": "1", "restitution": "1", "impact_ratio": "1",
         "peak_penetration": "m", "energy_balance_min": "J",
         "energy_balance_max": "J", "diverged_at": "s", "start": "s", "end": "s",
         "stiffness": "N/m", "contact_episodes": "1", "diverged": "1", "verdict": "1",
         "press_count": "1", "sent": "1", "lost": "1", "mean_delay": "s",
         "max_delay": "s", "reordered": "1", "rebounds": "1", "max_rebound": "m", "non_finite": "1",
         "passivity_margin_min": "J", "unpaid_energy.master": "J", "unpaid_energy.slave": "J",
         "position_drift_rms": "m", "position_drift_final": "m", "net_generated_energy": "J",
         "operator_presses": "1", "missed_presses": "1", "master_excursion": "m",
         "slave_excursion": "m", "felt_force_step_rms": "N", "felt_force_step_max": "N",
         "felt_force_hf_rms": "N", "tank_level_min": "J", "operator_energy": "J",
         **AXES_UNITS}
INTEGER_FIELDS = ("press_count", "rebounds", "contact_episodes", "operator_presses",
                  "missed_presses")


def metric_unit(name: str) -> str:
    """The unit of a flattened metric name such as `segments.1.free.damper_energy`."""
    return UNITS.get(name) or UNITS[name.rsplit(".", 1)[-1]]


def row_length(n_segments: int) -> int:
    return _N_RUN + _N_SEG * n_segments


def press_capacity(n_samples: int) -> int:
    """Rows a press table needs for a run of `n_samples` samples."""
    return n_samples // 2 + 1


class SummaryParams(NamedTuple):
    """What `summarise` takes of a scenario: this record's row, then the
    `telepass.metrics.contact.ContactParams` row (`telepass.sim.records`)."""

    sample_rate: float  # Hz
    q_w: float  # m, the wall; -inf without one (`Environment.has_wall`): never in contact
    mu: float  # position scale
    lam: float  # force scale
    delay: int  # samples, the forward channel's constant delay (`telepass.sim.delays.to_samples`)
    # what `telepass.metrics.energy.net_generated_energy` takes of the run's devices and preset
    master_mass: float  # kg
    slave_mass: float  # kg
    energy_scale: float  # eq. (15): weight of the slave's energies, lam/mu or 1
    credit_m: int  # NEVER, ALWAYS or WHEN_NEGATIVE: how the preset credits the master's friction
    credit_s: int  # and the slave's
    max_force: float  # N, the master actuator's saturation (inf: none)
    wall_sign: float = 1.0  # the wall's normal (1-DOF): in contact while wall_sign q_s < q_w


_summary = reader(SummaryParams, inline=True)
_contact = reader(ContactParams, inline=True)
N_SUMMARY = width(SummaryParams)


def summary_parameters(scenario: Scenario, preset: str | None = None) -> np.ndarray:
    """The `SummaryParams` and `ContactParams` rows of a run of `scenario` under `preset`
    (default: the scenario's own), end to end."""
    from telepass.config.devices import site_max_force
    from telepass.config.presets import energy_scale, plant_credits, resolve
    from telepass.sim.delays import to_samples

    env = scenario.environment
    q_w = env.wall_position if env.has_wall else -math.inf
    delay = int(to_samples(scenario.channel.direction("forward").delay,
                           float(scenario.sample_rate)))
    options = resolve(scenario.tdpc, preset)
    credits = plant_credits(options)
    if scenario.dof == 1:
        masses = scenario.master.mass, scenario.slave.mass
        max_force, wall_sign = site_max_force(scenario, "master") or math.inf, env.wall_normal[0]
    else:  # the rows are components along the normal (`telepass.metrics.normal`)
        masses, max_force, wall_sign = normal_parameters(scenario)
    return np.concatenate([to_row(SummaryParams(float(scenario.sample_rate), q_w,
                                                *normal_scales(scenario), delay,
                                                *masses, energy_scale(options, scenario),
                                                *credits, max_force, wall_sign)),
                           contact_parameters(scenario)])


@njit(**JIT, nogil=True)
def summarise(out, n_valid, n_total, starts, params, x_d, row, presses):
    """Fill `row` (RUN_FIELDS, SEGMENT_FIELDS) and `presses` from `out[:, :n_valid]`.

    `params` = `summary_parameters`; `x_d` = the operator's set-point at each sample (or
    empty when unknown: presses are then split by the gap alone, and operator presses and
    excursions are undefined); `presses` has `press_capacity(n_valid)` rows or more. Returns
    the number of presses.
    """
    sp = _summary(params)
    sample_rate, q_w, mu, lam, delay = sp.sample_rate, sp.q_w, sp.mu, sp.lam, sp.delay
    n_seg = starts.shape[0]
    diverged = n_valid < n_total
    row[:] = 0.0
    intent = x_d.shape[0] > 0 and n_valid > 0
    # the slave along the wall's normal, n q_s (the paper's wall: q_s itself, bit for bit)
    gap = sp.wall_sign * out[Q_S]
    pushing = sp.wall_sign * (mu * x_d[:n_valid]) < q_w  # the operator's intent, at the slave
    n_press = press_table(gap, out[V_S], out[Q_M], out[V_M], out[F_H], pushing, n_valid,
                          diverged, sample_rate, q_w, starts, params[N_SUMMARY:], presses)
    # per segment and phase: sums of F_pas^2, |F_pas|^2 (master), F_h^2, e_q^2, e_F^2, count,
    # drift^2, felt-force step^2, its largest |step|, high-passed felt force^2, step count
    sums = np.zeros((n_seg, 2, 11))
    fit_A, fit_b = np.zeros((n_seg, 4, 4)), np.zeros((n_seg, 4))  # felt force, in contact
    first_contact = np.full(n_seg, -1)
    H_min, H_max = math.inf, -math.inf
    err2, n_free = 0.0, 0
    margin_min, drift2, drift = math.inf, 0.0, 0.0
    in_contact_at = gap[:n_valid] < q_w
    drift_at = np.empty(n_valid)
    # the commanded ranges of master and slave (`telepass.metrics.intent`)
    lo_m = hi_m = lo_s = hi_s = 0.0
    if intent:
        lo_m = min(x_d[:n_valid].min(), out[Q_M, 0])
        hi_m = max(x_d[:n_valid].max(), out[Q_M, 0])
        lo_s = min(mu * lo_m, mu * hi_m, out[Q_S, 0])
        hi_s = max(mu * lo_m, mu * hi_m, out[Q_S, 0])
    hp = highpass_coefficients(FELT_HF_HZ, sample_rate)
    # the force on the operator's hand that chatters: the master actuator's (`telepass.metrics.
    # felt`); the filter starts at rest on the first force
    held = saturate(out[F_M, 0] + out[F_PAS, 0], sp.max_force) if n_valid else 0.0
    x1 = x2 = held
    y1 = y2 = 0.0
    seg = 0
    was_in_contact = False
    for k in range(n_valid):
        seg = segment_of(k, seg, starts, sample_rate)
        base = _N_RUN + _N_SEG * seg
        q_s = out[Q_S, k]
        in_contact = in_contact_at[k]
        F_pas, F_pas_s = out[F_PAS, k], out[F_PAS_S, k]
        energy = 0.0
        if k + 1 < n_valid:
            energy = (-F_pas * (out[Q_M, k + 1] - out[Q_M, k])
                      - F_pas_s * (out[Q_S, k + 1] - out[Q_S, k]))
        phase = 1 if in_contact else 0
        e_q = mu * out[Q_M, k] - q_s
        felt = -out[F_H, k]
        e_F = felt - lam * out[F_E, k]
        if in_contact:
            if k == 0 or not was_in_contact:
                row[base + SEG.contact_episodes] += 1.0
            row[base + SEG.max_penetration] = max(row[base + SEG.max_penetration], q_w - gap[k])
            if first_contact[seg] < 0:
                first_contact[seg] = k
            a_m = (out[V_M, k] - out[V_M, k - 1]) * sample_rate if k > 0 else 0.0
            fit_add(fit_A[seg], fit_b[seg], out[Q_M, k] - out[Q_M, first_contact[seg]],
                    out[V_M, k], a_m, felt)
        else:
            err2 += e_q * e_q
            n_free += 1
        row[base + SEG.free_duration + _N_PHASE * phase + PHASE.damper_energy] += energy
        drift = mu * out[Q_M, max(k - delay, 0)] - q_s
        drift_at[k] = drift
        held_before, held = held, saturate(out[F_M, k] + out[F_PAS, k], sp.max_force)
        y = highpass_step(hp, held, x1, x2, y1, y2)
        x1, x2, y1, y2 = held, x1, y, y1
        s = sums[seg, phase]
        s[0] += F_pas * F_pas + F_pas_s * F_pas_s
        s[1] += F_pas * F_pas
        s[2] += felt * felt
        s[3] += e_q * e_q
        s[4] += e_F * e_F
        s[5] += 1.0
        s[6] += drift * drift
        s[9] += y * y
        if k > 0:
            step = held - held_before
            s[7] += step * step
            s[8] = max(s[8], abs(step))
            s[10] += 1.0
        if intent:
            at = base + SEG.master_excursion
            row[at] = max(row[at], outside(out[Q_M, k], lo_m, hi_m))
            at = base + SEG.slave_excursion
            row[at] = max(row[at], outside(q_s, lo_s, hi_s))
        row[RUN.damper_energy] += energy
        H_min = min(H_min, out[H_ROW, k])
        H_max = max(H_max, out[H_ROW, k])
        margin_min = min(margin_min, out[MARGIN_M, k], out[MARGIN_S, k])
        drift2 += drift * drift
        was_in_contact = in_contact
    for i in range(n_press):
        p = presses[i]
        base = _N_RUN + _N_SEG * int(p[P_SEG])
        row[base + SEG.verdict] = max(row[base + SEG.verdict], p[P_VERDICT])
        row[base + SEG.press_count] += 1.0
        row[base + SEG.rebounds] += p[P_REBOUNDS]
        row[base + SEG.max_rebound] = max(row[base + SEG.max_rebound], p[P_MAX_REBOUND])
    growing = np.zeros(n_seg)
    growing_swings(drift_at, in_contact_at, n_valid, starts, sample_rate, growing)
    counts = np.zeros((n_seg, 2))  # operator presses, missed
    if intent:
        operator_presses(gap, q_w, pushing, n_valid, starts, sample_rate,
                         delay + _contact(params[N_SUMMARY:]).press_gap * sample_rate, counts)
    for i in range(n_seg):
        base = _N_RUN + _N_SEG * i
        if intent:
            row[base + SEG.operator_presses] = counts[i, 0]
            row[base + SEG.missed_presses] = counts[i, 1]
            runs_away = (row[base + SEG.master_excursion] > runaway_margin(lo_m, hi_m)
                         or row[base + SEG.slave_excursion] > runaway_margin(lo_s, hi_s))
        else:
            for field in (SEG.operator_presses, SEG.missed_presses, SEG.master_excursion,
                          SEG.slave_excursion):
                row[base + field] = math.nan
            runs_away = False
        if runs_away or growing[i] > 0.0:
            row[base + SEG.verdict] = max(row[base + SEG.verdict], RUNAWAY)
        if diverged and (i + 1 == n_seg or starts[i + 1] * sample_rate > n_valid):
            row[base + SEG.verdict] = DIVERGED  # the run diverged in this segment or before it
        if starts[i] * sample_rate > n_total - 1:
            row[base + SEG.verdict] = UNREACHED  # no sample of the run lies in it
        for phase in range(2):
            s = sums[i, phase]
            at = base + SEG.free_duration + _N_PHASE * phase
            row[at + PHASE.duration] = s[5] / sample_rate
            if s[5] > 0:
                row[at + PHASE.damper_force_rms] = math.sqrt(s[0] / s[5])
                row[at + PHASE.position_tracking_rms] = math.sqrt(s[3] / s[5])
                row[at + PHASE.felt_force_rms] = math.sqrt(s[2] / s[5])
                row[at + PHASE.force_tracking_rms] = math.sqrt(s[4] / s[5])
                row[at + PHASE.position_drift_rms] = math.sqrt(s[6] / s[5])
                row[at + PHASE.felt_force_hf_rms] = math.sqrt(s[9] / s[5])
            if s[10] > 0:
                row[at + PHASE.felt_force_step_rms] = math.sqrt(s[7] / s[10])
                row[at + PHASE.felt_force_step_max] = s[8]
            row[at + PHASE.damper_share] = math.sqrt(s[1] / s[2]) if s[2] > 0 else math.nan
        row[base + SEG.contact_felt_stiffness] = felt_stiffness(fit_A[i], fit_b[i])
    row[RUN.energy_balance_min] = H_min if n_valid else 0.0
    row[RUN.energy_balance_max] = H_max if n_valid else 0.0
    row[RUN.position_tracking_rms] = math.sqrt(err2 / n_free) if n_free else 0.0
    row[RUN.diverged] = 1.0 if diverged else 0.0
    row[RUN.diverged_at] = n_valid / sample_rate if diverged else math.nan
    if n_valid:
        row[RUN.passivity_margin_min] = margin_min
        row[RUN.unpaid_energy_master] = out[UNPAID_M, n_valid - 1]
        row[RUN.unpaid_energy_slave] = out[UNPAID_S, n_valid - 1]
        row[RUN.position_drift_rms] = math.sqrt(drift2 / n_valid)
        row[RUN.position_drift_final] = drift
    row[RUN.net_generated_energy] = net_generated_energy(
        out[W_M], out[W_S], out[W_H], out[W_E], out[V_M], out[V_S], n_valid, sp.master_mass,
        sp.slave_mass, sp.energy_scale, sp.credit_m, sp.credit_s)
    return n_press


def _clean(value: float, field: str, flags: list[str]) -> float | None:
    """A finite value, or None (an undefined optional field, or flagged as non-finite)."""
    if math.isfinite(value):
        return value
    if not (field in OPTIONAL and math.isnan(value)):
        flags.append(field)
    return None


def metrics_dict(row: np.ndarray, scenario: Scenario,
                 presses: np.ndarray | None = None) -> dict[str, Any]:
    """The `metrics.json` RUN dict (see the README) from a `summarise` row and press table.

    Without `presses` (as in a sweep) the segments carry no `presses` list and a null
    `felt_stiffness` no `felt_stiffness_reason` (a sweep's columns are numbers).
    """
    flags: list[str] = []
    run: dict[str, Any] = {name: _clean(v, name, flags)
                           for name, v in zip(RUN_FIELDS, row[:_N_RUN].tolist(), strict=True)}
    run["diverged"] = bool(run["diverged"])
    run["unpaid_energy"] = {port: run.pop(f"unpaid_energy.{port}") for port in ("master", "slave")}
    env = scenario.environment
    mu, lam = normal_scales(scenario)
    ends = [seg.start for seg in env.segments[1:]] + [scenario.duration]
    segments = []
    for i, (seg, end) in enumerate(zip(env.segments, ends, strict=True)):
        values = row[_N_RUN + _N_SEG * i: _N_RUN + _N_SEG * (i + 1)].tolist()
        entry: dict[str, Any] = {"start": seg.start,
                                 "end": max(seg.start, min(end, scenario.duration)),
                                 "stiffness": seg.stiffness}
        for name, value in zip(SEGMENT_FIELDS, values, strict=True):
            phase, _, field = name.rpartition(".")
            (entry.setdefault(phase, {}) if phase else entry)[field] = _clean(value, field, flags)
        entry["verdict"] = VERDICTS[int(values[SEG.verdict])]
        for field in INTEGER_FIELDS:
            entry[field] = None if entry[field] is None else int(entry[field])
        contact = entry["contact"]
        contact["felt_stiffness"], reason = described_stiffness(
            values[SEG.contact_felt_stiffness],
            round(contact["duration"] * scenario.sample_rate))
        if presses is not None:
            contact["felt_stiffness_reason"] = reason
        contact["scaled_wall_stiffness"] = mu * lam * seg.stiffness
        if presses is not None:
            entry["presses"] = [press_dict(p, scenario.sample_rate, flags)
                                for p in presses if int(p[P_SEG]) == i]
        segments.append(entry)
    return {"segments": segments, **run, "non_finite": bool(flags),
            "channel": channel_statistics(scenario)}


def press_dict(p: np.ndarray, sample_rate: float, flags: list[str]) -> dict[str, Any]:
    values = dict(zip(PRESS_FIELDS, p.tolist(), strict=True))
    return {"start": values["start"] / sample_rate, "end": values["end"] / sample_rate,
            "verdict": VERDICTS[int(values["verdict"])], "rebounds": int(values["rebounds"]),
            "max_rebound": _clean(values["max_rebound"], "max_rebound", flags),
            "rebound_ratio": _clean(values["rebound_ratio"], "rebound_ratio", flags),
            "restitution": _clean(values["restitution"], "restitution", flags),
            "impact_ratio": _clean(values["impact_ratio"], "impact_ratio", flags),
            "peak_penetration": _clean(values["peak_penetration"], "peak_penetration", flags),
            "contact_episodes": int(values["contact_episodes"]),
            **dict(zip(("felt_stiffness", "felt_stiffness_reason"),
                       described_stiffness(values["felt_stiffness"], None), strict=True)),
            "complete": bool(values["complete"])}


def setpoint_at_samples(scenario: Scenario, n_samples: int) -> np.ndarray:
    """The operator's set-point x_d at samples k = 0 .. n_samples - 1 (as the batch has it);
    read-only, shared by the runs that agree on it (`telepass.sim.setpoints.sample_table`);
    with dof > 1 its component along the paper wall's normal, n . x_d."""
    from telepass.sim.setpoints import sample_table

    if scenario.dof > 1:
        return setpoint_along_normal(scenario, n_samples)

    return sample_table(scenario.human.setpoint, float(scenario.sample_rate), n_samples)


def run_summary(scenario: Scenario, out: np.ndarray, n_valid: int, preset: str | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """The `summarise` row and press table of one kernel output (`out` of `run_sites`) of a
    run under `preset` (default: the scenario's own)."""
    row = np.empty(row_length(len(scenario.environment.segments)))
    presses = np.empty((press_capacity(n_valid), len(PRESS_FIELDS)))
    n = summarise(out, n_valid, out.shape[1],
                  np.array([seg.start for seg in scenario.environment.segments]),
                  summary_parameters(scenario, preset),
                  setpoint_at_samples(scenario, out.shape[1]),
                  row, presses)
    return row, presses[:n]


def kernel_metrics(scenario: Scenario, out: np.ndarray, n_valid: int,
                   preset: str | None = None) -> dict[str, Any]:
    """Metrics of one kernel output, with each segment's presses; under the preset two-layer
    also the least level of either tank and the energy its tank-level controller drew from
    the operator (J)."""
    row, presses = run_summary(scenario, out, n_valid, preset)
    metrics = metrics_dict(row, scenario, presses)
    if scenario.environment.walls and scenario.dof == 1:  # dof > 1: `summary_nd`'s
        metrics["walls"] = further_walls_dicts(scenario, out, n_valid)
    if preset == "two-layer" and n_valid:
        metrics["tank_level_min"] = float(min(out[TANK_M, :n_valid].min(),
                                              out[TANK_S, :n_valid].min()))
        metrics["operator_energy"] = float(out[OPERATOR_ENERGY, n_valid - 1])
    return metrics


def further_walls_dicts(scenario: Scenario, out: np.ndarray, n_valid: int) -> list[dict]:
    """Each further wall's contact: its key, press count, worst verdict (`no-contact` without
    a press), rebounds and presses (each with the index of the wall's segment it began in)."""
    x_d = setpoint_at_samples(scenario, out.shape[1])
    return [wall_dict(f"environment.walls.{i}", table, scenario.sample_rate)
            for i, table in enumerate(further_wall_presses(scenario, out, n_valid, x_d))]


def wall_dict(key: str, table: np.ndarray, sample_rate: float, **fields) -> dict[str, Any]:
    """One wall's entry of `metrics["walls"]` from its press table: key, press count, worst
    verdict, rebounds, then `fields`, then the presses."""
    flags: list[str] = []
    presses = [{**press_dict(p, sample_rate, flags), "segment": int(p[P_SEG])} for p in table]
    worst = max((int(p[P_VERDICT]) for p in table), default=VERDICTS.index("no-contact"))
    return {"key": key, "press_count": len(presses), "verdict": VERDICTS[worst],
            "rebounds": sum(p["rebounds"] for p in presses), **fields, "presses": presses}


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
