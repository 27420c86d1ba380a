"""The complementarity map: where the FD design guarantees, where the TDPC must act.

The contact task is the scenario with one wall stiffness K_e in every segment (each segment
keeps its time window, and the scenario is meant to hold one press per segment, as the paper's
does). For each swept K_e it records whether the chain without TDPC is stable in contact (it
does not diverge and no segment has more than one contact episode: no bounce) and what the
`standard` and `extended` TDPC cost in free space and in contact. Over (K_e, mu*lam) it maps
no-TDPC stability against the BEP bound (eq. 6) and the absolute-stability bound (eq. 5).

The BEP bound is sufficient, so no unstable point may lie inside the region it guarantees;
`violations` counts those that do, and must be 0.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from telepass.analysis.design import absolute_stability_limit, bep_guaranteed_ke_max, bep_limit
from telepass.errors import ScenarioError
from telepass.grid import Point, check_points, parse_spec
from telepass.loading import load_scenario
from telepass.provenance import preset_options
from telepass.scenario import Scenario
from telepass.sweeps import metric_columns, run_points

PRESETS = ("none", "standard", "extended")
DEFAULT_KE = "100:10000:40log"
DEFAULT_MU_LAMBDA = "0.05:5:40log"
DEFAULT_FRACTION = 0.01


def _stiffness_overrides(base: Scenario, ke: float) -> dict[str, float]:
    return {f"environment.segments.{i}.stiffness": ke
            for i in range(len(base.environment.segments))}


def _axis(spec: list[float] | str | None, default: str, option: str) -> list[float]:
    if spec is None or isinstance(spec, str):
        values = parse_spec(None, default if spec is None else spec, option)
    else:
        values = list(spec)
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

    def stable(self, row: int) -> bool:
        return not self.get(row, "diverged") and all(
            self.get(row, f"segments.{i}.contact_episodes") <= 1 for i in range(self.n_segments))

    def phase(self, row: int, phase: str) -> dict[str, float]:
        """Damper energy and RMS force over all segments' free-space (or contact) samples."""
        energy = duration = square = 0.0
        for i in range(self.n_segments):
            d = self.get(row, f"segments.{i}.{phase}.duration")
            rms = self.get(row, f"segments.{i}.{phase}.damper_force_rms")
            energy += self.get(row, f"segments.{i}.{phase}.damper_energy")
            duration += d
            square += rms * rms * d
        return {"duration": duration, "damper_energy": energy,
                "damper_force_rms": math.sqrt(square / duration) if duration else 0.0}


def complementarity(scenario: Scenario | str, ke: list[float] | str | None = None,
                    mu_lambda: list[float] | str | None = None,
                    fraction: float = DEFAULT_FRACTION, executor=None,
                    progress=None) -> dict[str, Any]:
    """The `complementarity.json` dict (see the README) of a scenario."""
    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    kes = _axis(ke, DEFAULT_KE, "--ke")
    mls = _axis(mu_lambda, DEFAULT_MU_LAMBDA, "--mu-lambda")
    if not (math.isfinite(fraction) and 0 < fraction < 1):
        raise ScenarioError("--fraction", None, f"must be between 0 and 1 (got {fraction})")
    mu = base.controller.position_scale
    line: list[Point] = [(_stiffness_overrides(base, k), p) for k in kes for p in PRESETS]
    grid: list[Point] = [({**_stiffness_overrides(base, k), "controller.force_scale": ml / mu},
                          "none") for ml in mls for k in kes]
    check_points(base, line[::len(PRESETS)] + grid, "--ke/--mu-lambda")
    table = _Table(base, run_points(base, line + grid, executor, progress=progress)["values"])

    per_ke = []
    for i, k in enumerate(kes):
        rows = {p: i * len(PRESETS) + j for j, p in enumerate(PRESETS)}
        per_ke.append({
            "ke": k,
            "none_stable": table.stable(rows["none"]),
            "presets": {p: {"diverged": bool(table.get(r, "diverged")),
                            "contact_episodes": [int(table.get(r, f"segments.{s}.contact_episodes"))
                                                 for s in range(table.n_segments)],
                            "damper_energy": table.get(r, "damper_energy"),
                            "free": table.phase(r, "free"), "contact": table.phase(r, "contact")}
                        for p, r in rows.items()},
        })
    stable_map = np.array([[table.stable(len(line) + a * len(kes) + b) for b in range(len(kes))]
                           for a in range(len(mls))])
    bep = [bep_limit(base, k) for k in kes]
    violations = [{"ke": k, "mu_lambda": ml}
                  for a, ml in enumerate(mls) for b, k in enumerate(kes)
                  if not stable_map[a, b] and (bep[b] is None or ml <= bep[b])]
    onset = next((e["ke"] for e in per_ke if not e["none_stable"]), None)
    activation = next((e["ke"] for e in per_ke if e["presets"]["extended"]["damper_energy"]
                       > fraction * e["presets"]["standard"]["damper_energy"]), None)
    guaranteed = bep_guaranteed_ke_max(base)
    return {
        "scenario": base.name,
        "mu_lambda": mu * base.controller.force_scale,
        "fraction": fraction,
        "fd_guaranteed_ke_max": guaranteed,
        "instability_onset_ke": onset,
        "extended_activation_ke": activation,
        "onset_beyond_guarantee": onset is None or (guaranteed is not None
                                                    and onset >= guaranteed),
        "per_ke": per_ke,
        "map": {"ke": kes, "mu_lambda": mls, "none_stable": stable_map.tolist(),
                "bep_mu_lambda_max": bep,
                "absolute_stability_mu_lambda_max": absolute_stability_limit(base),
                "violations": violations},
        "tdpc_options": preset_options(base, PRESETS),
    }


def summary_markdown(report: dict[str, Any]) -> str:
    """What the map says about the paper's claim, in a few lines, from the measured numbers."""
    g, onset = report["fd_guaranteed_ke_max"], report["instability_onset_ke"]
    act, frac = report["extended_activation_ke"], report["fraction"]
    per_ke, m = report["per_ke"], report["map"]
    inside = [e for e in per_ke if g is None or e["ke"] <= g]
    unstable = [e for e in per_ke if not e["none_stable"]]
    rescued = [e for e in unstable if max(e["presets"]["extended"]["contact_episodes"]) <= 1
               and not e["presets"]["extended"]["diverged"]]
    kes = [e["ke"] for e in per_ke]
    lines = [f"# Complementarity map: {report['scenario']} (mu*lam = {report['mu_lambda']:.4g})",
             "",
             f"Swept wall stiffness {kes[0]:.4g} ... {kes[-1]:.4g} N/m ({len(kes)} values); "
             f"the map covers {len(m['ke'])} x {len(m['mu_lambda'])} (K_e, mu*lam) points "
             "without TDPC. Stable contact: no divergence and one contact episode per press.",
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
                     f"`extended` keeps one contact episode per press at {len(rescued)}.")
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
                       "prevent a second contact episode")
    lines += ["", "What this says about the paper's claim (Sections IV, VI, VII): "
              + ("the FD design covers the walls it was designed for, and beyond them the "
                 "chain needs the TDPC." if holds else
                 "the map CONTRADICTS the FD guarantee; this is a bug to find.")]
    if caveats:
        lines[-1] += (" The complementarity is not perfect, as the paper notes in Section VII: "
                      + "; ".join(caveats) + ".")
    lines.append("")
    return "\n".join(lines)
