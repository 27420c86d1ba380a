"""The complementarity map: where the FD design guarantees, where the TDPC must act.

The contact task is the scenario with one wall stiffness K_e in every segment (each segment
keeps its time window and may hold any number of presses). For each swept K_e it records the
contact verdict of the chain without TDPC (`telepass.metrics.contact`: stable when no press bounces
and
the run does not diverge; no evidence when the slave never reaches the wall) and what the
`standard` and `extended` TDPC cost in free space and in contact: damper energy, and the
transparency figures of `telepass.metrics.summary`. Over (K_e, mu*lam) it maps the no-TDPC verdict
against the BEP bound (eq. 6) and the absolute-stability bound (eq. 5).

The BEP bound is sufficient, so no bouncing or diverging point may lie inside the region it
guarantees; `violations` lists those that do, and must be empty. Points without contact are
listed in `no_contact`: they neither confirm nor contradict the bound.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from telepass.analysis.design import (
    absolute_stability_limit,
    bep_guaranteed_ke_max,
    bep_limit,
    bep_limit_curve,
    check_model,
    has_closed_form,
)
from telepass.config.loading import load_scenario
from telepass.config.schema import Scenario
from telepass.controllers.gains import force_scale_overrides
from telepass.errors import ScenarioError
from telepass.io.provenance import preset_options
from telepass.metrics.contact import VERDICTS, is_unstable
from telepass.studies.sweep.grid import Point, check_count, check_points, parse_spec
from telepass.studies.sweep.run import metric_columns, run_points

PRESETS = ("none", "standard", "extended")
DEFAULT_KE = "100:10000:40log"
DEFAULT_FRACTION = 0.01


def _stiffness_overrides(base: Scenario, ke: float) -> dict[str, float]:
    return {f"environment.segments.{i}.stiffness": ke
            for i in range(len(base.environment.segments))}


def _axis(spec: list[float] | str, option: str) -> list[float]:
    values = parse_spec(None, spec, option) if isinstance(spec, str) else list(spec)
    for v in values:
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ScenarioError(option, None, f"values must be numbers > 0 (got {v!r})")
    return sorted(float(v) for v in values)


class _Table:
    """Flattened metrics of run points, by column name."""

    def __init__(self, base: Scenario, values: np.ndarray):
        self.index = {name: j for j, name in enumerate(metric_columns(base))}
        self.values = values
        self.n_segments = len(base.environment.segments)

    def get(self, row: int, name: str) -> float:
        return float(self.values[row, self.index[name]])

    def optional(self, row: int, name: str) -> float | None:
        value = self.get(row, name)
        return None if math.isnan(value) else value

    def verdicts(self, row: int) -> list[str]:
        return [VERDICTS[int(self.get(row, f"segments.{i}.verdict"))]
                for i in range(self.n_segments)]

    def stable(self, row: int) -> bool | None:
        """No segment bounces or diverges; None (no evidence) when the slave never touched."""
        verdicts = self.verdicts(row)
        if any(is_unstable(v) for v in verdicts):
            return False
        return None if all(v == "no-contact" for v in verdicts) else True

    def phase(self, row: int, phase: str) -> dict[str, float | None]:
        """Damper and transparency figures over all segments' free-space (or contact) samples.

        Energies and durations add up; RMS values combine weighted by duration; the damper's
        share is RMS(F_pas) / RMS(F_h) over the phase (null when no force is felt).
        """
        total = {"duration": 0.0, "damper_energy": 0.0}
        squares = dict.fromkeys(_RMS_FIELDS, 0.0)
        pas2 = 0.0
        for i in range(self.n_segments):
            prefix = f"segments.{i}.{phase}."
            d = self.get(row, prefix + "duration")
            total["duration"] += d
            total["damper_energy"] += self.get(row, prefix + "damper_energy")
            for field in _RMS_FIELDS:
                squares[field] += self.get(row, prefix + field) ** 2 * d
            share = self.optional(row, prefix + "damper_share")
            if share is not None:
                pas2 += (share * self.get(row, prefix + "felt_force_rms")) ** 2 * d
        duration = total["duration"]
        result: dict[str, float | None] = dict(total)
        result.update({f: math.sqrt(squares[f] / duration) if duration else 0.0
                       for f in _RMS_FIELDS})
        felt2 = squares["felt_force_rms"]
        result["damper_share"] = math.sqrt(pas2 / felt2) if felt2 > 0 else None
        return result

    def felt_stiffness(self, row: int) -> float | None:
        """The mean over segments of the stiffness felt in contact (null without contact)."""
        values = [self.optional(row, f"segments.{i}.contact.felt_stiffness")
                  for i in range(self.n_segments)]
        found = [v for v in values if v is not None]
        return sum(found) / len(found) if found else None


_RMS_FIELDS = ("damper_force_rms", "position_tracking_rms", "felt_force_rms",
               "force_tracking_rms")


def default_mu_lambda(base: Scenario, kes: list[float], count: int = 40,
                      model: str = "continuous") -> list[float]:
    """A log axis centred on what matters: the scenario's mu*lam and its FD bounds.

    From a third of the smallest to three times the largest of: the scenario's mu*lam, the
    absolute-stability bound (eq. 5) and the BEP bounds (eq. 6) at the swept stiffnesses.
    """
    c = base.controller
    marks = [c.position_scale * c.force_scale, absolute_stability_limit(base, model),
             *(bep_limit(base, k, model) for k in (kes[0], kes[-1]))]
    found = [m for m in marks if m is not None and m > 0]
    return np.geomspace(min(found) / 3, max(found) * 3, count).tolist()


def _preset_entry(table: _Table, row: int) -> dict[str, Any]:
    return {"diverged": bool(table.get(row, "diverged")),
            "verdicts": table.verdicts(row),
            "contact_episodes": [int(table.get(row, f"segments.{s}.contact_episodes"))
                                 for s in range(table.n_segments)],
            "rebounds": [int(table.get(row, f"segments.{s}.rebounds"))
                         for s in range(table.n_segments)],
            "damper_energy": table.get(row, "damper_energy"),
            "free": table.phase(row, "free"),
            "contact": {**table.phase(row, "contact"),
                        "felt_stiffness": table.felt_stiffness(row)}}


def complementarity(scenario: Scenario | str, ke: list[float] | str | None = None,
                    mu_lambda: list[float] | str | None = None,
                    fraction: float = DEFAULT_FRACTION, executor=None,
                    progress=None, model: str = "continuous") -> dict[str, Any]:
    """The `complementarity.json` dict (see the README) of a scenario.

    `model` is the FD model of the guaranteed region (`telepass.analysis.design.MODELS`):
    `continuous`, the paper's, or `sampled`, the two-port as the kernel runs it.
    """
    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    check_model(model)
    kes = _axis(DEFAULT_KE if ke is None else ke, "--ke")
    mls = (default_mu_lambda(base, kes, model=model) if mu_lambda is None
           else _axis(mu_lambda, "--mu-lambda"))
    if not (math.isfinite(fraction) and 0 < fraction < 1):
        raise ScenarioError("--fraction", None, f"must be between 0 and 1 (got {fraction})")
    check_count(len(kes) * (len(PRESETS) + len(mls)), "--ke/--mu-lambda")
    mu, lam = base.controller.position_scale, base.controller.force_scale
    line: list[Point] = [(_stiffness_overrides(base, k), p) for k in kes for p in PRESETS]
    grid: list[Point] = [({**_stiffness_overrides(base, k),
                           **force_scale_overrides(base.controller, ml / mu)}, "none")
                         for ml in mls for k in kes]
    check_points(base, line[::len(PRESETS)] + grid, "--ke/--mu-lambda")
    table = _Table(base, run_points(base, line + grid, executor, progress=progress)["values"])

    per_ke = []
    for i, k in enumerate(kes):
        rows = {p: i * len(PRESETS) + j for j, p in enumerate(PRESETS)}
        per_ke.append({"ke": k, "none_stable": table.stable(rows["none"]),
                       "scaled_wall_stiffness": mu * lam * k,
                       "presets": {p: _preset_entry(table, r) for p, r in rows.items()}})
    cells = [[len(line) + a * len(kes) + b for b in range(len(kes))] for a in range(len(mls))]
    stable_map = [[table.stable(r) for r in row] for row in cells]
    bep = [bep_limit(base, k, model) for k in kes]
    violations = [{"ke": k, "mu_lambda": ml}
                  for a, ml in enumerate(mls) for b, k in enumerate(kes)
                  if stable_map[a][b] is False and (bep[b] is None or ml <= bep[b])]
    no_contact = [{"ke": k, "mu_lambda": ml}
                  for a, ml in enumerate(mls) for b, k in enumerate(kes)
                  if stable_map[a][b] is None]
    onset = next((e["ke"] for e in per_ke if e["none_stable"] is False), None)
    activation = next((e["ke"] for e in per_ke if e["presets"]["extended"]["damper_energy"]
                       > fraction * e["presets"]["standard"]["damper_energy"]), None)
    guaranteed = bep_guaranteed_ke_max(base, model)
    return {
        "scenario": base.name,
        "model": model,
        "mu_lambda": mu * lam,
        "fraction": fraction,
        "fd_guaranteed_ke_max": guaranteed,
        "instability_onset_ke": onset,
        "extended_activation_ke": activation,
        "onset_beyond_guarantee": onset is None or (guaranteed is not None
                                                    and onset >= guaranteed),
        "per_ke": per_ke,
        "map": {"ke": kes, "mu_lambda": mls, "none_stable": stable_map,
                "verdicts": [[_worst(table.verdicts(r)) for r in row] for row in cells],
                "bep_mu_lambda_max": bep, "bep_curve": _bep_curve(base, kes, bep, model),
                "absolute_stability_mu_lambda_max": absolute_stability_limit(base, model),
                "violations": violations, "no_contact": no_contact},
        "tdpc_options": preset_options(base, PRESETS),
    }


def _bep_curve(base: Scenario, kes: list[float], bep: list[float | None], model: str
               ) -> dict[str, list[float | None]]:
    """The eq. (6) bound on a fine K_e grid where it has a closed form, else at the swept K_e."""
    if model != "continuous" or not has_closed_form(base):
        return {"ke": kes, "mu_lambda_max": bep}
    fine = np.geomspace(kes[0], kes[-1], 200)
    values = bep_limit_curve(base, fine)
    return {"ke": fine.tolist(),
            "mu_lambda_max": [float(v) if math.isfinite(v) else None for v in values]}


def _worst(verdicts: list[str]) -> str:
    return max(verdicts, key=VERDICTS.index)


def summary_markdown(report: dict[str, Any]) -> str:
    """What the map says about the paper's claim, in a few lines, from the measured numbers."""
    g, onset = report["fd_guaranteed_ke_max"], report["instability_onset_ke"]
    act, frac = report["extended_activation_ke"], report["fraction"]
    per_ke, m = report["per_ke"], report["map"]
    inside = [e for e in per_ke if g is None or e["ke"] <= g]
    unstable = [e for e in per_ke if e["none_stable"] is False]
    rescued = [e for e in unstable
               if not any(is_unstable(v) for v in e["presets"]["extended"]["verdicts"])]
    kes = [e["ke"] for e in per_ke]
    lines = [f"# Complementarity map: {report['scenario']} (mu*lam = {report['mu_lambda']:.4g}, "
             f"{report['model']} FD model)",
             "",
             f"Swept wall stiffness {kes[0]:.4g} ... {kes[-1]:.4g} N/m ({len(kes)} values); "
             f"the map covers {len(m['ke'])} x {len(m['mu_lambda'])} (K_e, mu*lam) points "
             "without TDPC. Unstable contact: a press that bounces (rebounds that do not shrink, "
             "or keep coming to its end) or a run that diverges; a point whose slave never "
             "reaches the wall is no evidence either way.",
             "",
             "- FD design: this mu*lam is BEP-guaranteed (eq. 6) for walls up to "
             + ("every stiffness." if g is None else f"**{g:.4g} N/m**.")]
    if onset is None:
        lines.append("- Without TDPC, no swept stiffness makes the contact unstable.")
    else:
        ratio = f", {onset / g:.2f} x the guaranteed stiffness" if g else ""
        lines.append(f"- Without TDPC, the contact first bounces at **{onset:.4g} N/m**{ratio}.")
    lines.append("- The BEP bound holds as a sufficient condition: no unstable map point lies "
                 "inside the region it guarantees." if not m["violations"] else
                 f"- {len(m['violations'])} unstable map points lie inside the region the BEP "
                 "bound guarantees: a bug to find (see `map.violations`).")
    if m["no_contact"]:
        lines.append(f"- {len(m['no_contact'])} map points gave no evidence: the slave never "
                     "reached the wall there (`map.no_contact`).")
    ext_inside = max((e["presets"]["extended"]["damper_energy"] for e in inside), default=0.0)
    if inside:
        worst = max(inside, key=lambda e: e["presets"]["extended"]["damper_energy"])
        std = worst["presets"]["standard"]
        mostly_free = all(e["presets"]["standard"]["free"]["damper_energy"]
                          > e["presets"]["standard"]["contact"]["damper_energy"] for e in inside)
        lines.append(
            f"- Inside the guaranteed region the `extended` TDPC takes at most {ext_inside:.3g} J"
            f" ({ext_inside / max(std['damper_energy'], 1e-300):.1%} of `standard`, at "
            f"{worst['ke']:.4g} N/m); `standard` takes "
            f"{min(e['presets']['standard']['damper_energy'] for e in inside):.3g} J or more"
            + (", most of it in free space." if mostly_free else "."))
    lines.append(
        f"- `extended` takes more than {frac:.0%} of what `standard` takes from "
        + (f"**{act:.4g} N/m** on." if act is not None else "no swept stiffness."))
    if unstable:
        lines.append(f"- Where the chain alone is unstable ({len(unstable)} stiffnesses), "
                     f"`extended` keeps every press from bouncing at {len(rescued)}.")
    lines += transparency_lines(inside, g)
    holds = not m["violations"] and (onset is None or g is None or onset >= g)
    caveats = []
    if ext_inside > 0:
        caveats.append("the `extended` TDPC is not silent inside the guaranteed region (it "
                       "dissipates a little there)")
    if onset is not None and g is not None and onset > g:
        caveats.append("the guarantee is conservative (the chain alone stays stable beyond it, "
                       f"up to {onset:.4g} N/m)")
    if unstable and len(rescued) < len(unstable):
        caveats.append("on the stiffest walls the damper at the master does not always "
                       "stop the bouncing")
    lines += ["", "What this says about the paper's claim (Sections IV, VI, VII): "
              + ("the FD design covers the walls it was designed for, and beyond them the "
                 "chain needs the TDPC." if holds else
                 "the map CONTRADICTS the FD guarantee; this is a bug to find.")]
    if caveats:
        lines[-1] += (" The complementarity is not perfect, as the paper notes in Section VII: "
                      + "; ".join(caveats) + ".")
    lines.append("")
    return "\n".join(lines)


def transparency_lines(inside: list[dict[str, Any]], guaranteed: float | None) -> list[str]:
    """The transparency cost of each preset where the FD design guarantees the contact."""
    if not inside:
        return []
    where = ("at every swept stiffness" if guaranteed is None
             else f"for walls up to {guaranteed:.4g} N/m")
    lines = ["", f"Transparency cost of each preset {where} (mean over those stiffnesses):", "",
             "| preset | free: force error RMS [N] | free: damper share | "
             "contact: force error RMS [N] | contact: damper share | felt / scaled stiffness |",
             "|---|---|---|---|---|---|"]
    for preset in PRESETS:
        entries = [e["presets"][preset] for e in inside]
        ratios = [p["contact"]["felt_stiffness"] / e["scaled_wall_stiffness"]
                  for e, p in zip(inside, entries, strict=True)
                  if p["contact"]["felt_stiffness"] is not None]
        lines.append(
            f"| {preset} | {_mean(p['free']['force_tracking_rms'] for p in entries):.3f} | "
            f"{_mean(p['free']['damper_share'] for p in entries):.1%} | "
            f"{_mean(p['contact']['force_tracking_rms'] for p in entries):.3f} | "
            f"{_mean(p['contact']['damper_share'] for p in entries):.1%} | "
            + (f"{_mean(ratios):.2f} |" if ratios else "- |"))
    return lines


def _mean(values) -> float:
    found = [v for v in values if v is not None]
    return sum(found) / len(found) if found else math.nan
