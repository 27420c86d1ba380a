"""What real hardware does to the TDPC presets on the paper scenario (not in the paper).

Encoder quantisation and force-sensor noise and bias are known to make energy observers drift:
quantised positions give noisy backward-difference velocities, so the co-energy and dissipation
terms of eq. (10)-(12) stop cancelling and the balance walks; a force bias books energy in one
direction. `telepass reproduce` reports the table in its summary.md.
"""

from __future__ import annotations

from typing import Any

from telepass.config.loading import load_scenario
from telepass.metrics.contact import segment_verdicts
from telepass.sim.result import Result
from telepass.sim.simulate import simulate

CONDITIONS: dict[str, dict[str, Any]] = {
    "ideal": {},
    "encoder 20 um": {"sensors.position_resolution": 2e-5},
    "encoder 0.1 mm": {"sensors.position_resolution": 1e-4},
    "force noise 0.5 N": {"sensors.force_noise": 0.5},
    "force bias 0.2 N": {"sensors.force_bias": 0.2},
    "saturation 10 N": {"actuators.max_force": 10.0},
}
PRESETS = ("standard", "extended-full", "extended", "extended-conservative")


def hardware_runs() -> dict[str, dict[str, Result]]:
    """{condition: {preset: run}} on the paper scenario (seed 0 for the noise)."""
    return {name: {p: simulate(load_scenario("paper", overrides), p) for p in PRESETS}
            for name, overrides in CONDITIONS.items()}


def hardware_markdown(runs: dict[str, dict[str, Result]]) -> list[str]:
    lines = ["", "## Sensor and actuator non-idealities (not in the paper)", "",
             "The paper scenario with one non-ideality at a time. Damper energy over the whole "
             "run; damper RMS force in free space, segment 1; the range of the balance H.", "",
             "| condition | preset | damper energy [J] | free-space RMS [N] | contact verdicts | "
             "H min .. max [J] | diverged |", "|---|---|---|---|---|---|---|"]
    for name, by_preset in runs.items():
        for preset, r in by_preset.items():
            m = r.metrics
            lines.append(
                f"| {name} | {preset} | {m['damper_energy']:.4f} | "
                f"{m['segments'][0]['free']['damper_force_rms']:.3f} | "
                f"{segment_verdicts(m)} | "
                f"{m['energy_balance_min']:.3f} .. {m['energy_balance_max']:.3f} | "
                f"{'yes' if m['diverged'] else 'no'} |")
    ideal, coarse = runs["ideal"]["extended"], runs["encoder 0.1 mm"]["extended"]
    ratio = (coarse.metrics["segments"][0]["free"]["damper_force_rms"]
             / max(ideal.metrics["segments"][0]["free"]["damper_force_rms"], 1e-300))
    lines += ["", f"A 0.1 mm encoder multiplies the `extended` TDPC's free-space damper force by "
              f"{ratio:.1f}: quantised velocities make its balance drift, and the damper acts "
              "where the ideal chain needs none."]
    biased = runs["force bias 0.2 N"]["extended"].metrics
    lines.append(
        f"A 0.2 N force bias makes the `extended` balance build up to "
        f"{biased['energy_balance_max']:.3f} J (ideal: {ideal.metrics['energy_balance_max']:.3f}"
        f" J); contact verdicts per segment {segment_verdicts(biased)} (ideal: "
        f"{segment_verdicts(ideal.metrics)}).")
    return lines
