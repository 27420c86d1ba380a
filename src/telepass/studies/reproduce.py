"""Section VI of the paper, reproduced: Fig. 3 (balances in free space) and Figs. 4-7.

Each of the paper's statements about those figures is checked against a measured metric; the
verdicts are computed here from the runs, and `summary.md` shows statement, measure and value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from telepass.analysis.operator import operator_report, operator_sentence
from telepass.config.loading import load_scenario
from telepass.config.presets import resolve
from telepass.io import provenance
from telepass.io.jsontext import to_json
from telepass.io.outputs import OutputDir
from telepass.metrics.contact import is_unstable, segment_verdicts
from telepass.plotting.runs import plot_balances, plot_compare
from telepass.sim.result import Result
from telepass.sim.simulate import simulate
from telepass.studies.hardware_effects import CONDITIONS, hardware_markdown, hardware_runs

FIGURE_PRESETS = {"fig4": "none", "fig5": "standard", "fig6": "extended-full", "fig7": "extended"}
FIG3_BALANCES = {"standard": "eq. (8), no device dynamics",
                 "extended-full": "eq. (9): full compensation of the device dynamics",
                 "extended": "partial compensation (preset 'extended')"}
QUIET_FRACTION = 0.10  # extended's free-space damper RMS at most this fraction of standard's
NEAR_ZERO_FRACTION = 0.10  # partial balance stays within this fraction of the full build-up


@dataclass(frozen=True)
class Claim:
    figure: str
    statement: str
    measure: str
    value: str
    holds: bool


def fig3_runs() -> dict[str, Result]:
    """The three balances of Fig. 3 on one free-space motion with the damper off."""
    scenario = load_scenario("free-space")
    return {preset: simulate(scenario, preset) for preset in FIG3_BALANCES}


def section6_runs() -> dict[str, Result]:
    """The paper scenario with the presets of Figs. 4-7."""
    scenario = load_scenario("paper")
    return {fig: simulate(scenario, preset) for fig, preset in FIGURE_PRESETS.items()}


def _segments(result: Result) -> list[dict]:
    return result.metrics["segments"]


def fig3_claims(runs: dict[str, Result]) -> list[Claim]:
    std, full, part = runs["standard"], runs["extended-full"], runs["extended"]
    half = len(full.H) // 2
    build_up = float(full.H[-1])
    part_abs = float(abs(part.H).max())
    return [
        Claim("Fig. 3", "the eq. (8) balance falls below zero in free space",
              "min H (standard)", f"{std.H.min():.4f} J", bool(std.H.min() < 0)),
        Claim("Fig. 3", "with full compensation (eq. 9) energy builds up",
              "H at mid-run -> end (extended-full)", f"{full.H[half]:.4f} -> {build_up:.4f} J",
              bool(build_up > full.H[half] > 0)),
        Claim("Fig. 3", "partial compensation stays near zero",
              f"max |H| (extended) vs {NEAR_ZERO_FRACTION:.0%} of the full build-up",
              f"{part_abs:.4f} J vs {NEAR_ZERO_FRACTION * build_up:.4f} J",
              bool(part_abs <= NEAR_ZERO_FRACTION * build_up)),
    ]


def section6_claims(runs: dict[str, Result]) -> list[Claim]:
    metrics = {fig: r.metrics for fig, r in runs.items()}
    none, std, full, ext = (metrics[f]["segments"] for f in ("fig4", "fig5", "fig6", "fig7"))
    std_rms = std[0]["free"]["damper_force_rms"]
    ext_rms = ext[0]["free"]["damper_force_rms"]
    e_std, e_ext = std[0]["contact"]["damper_energy"], ext[0]["contact"]["damper_energy"]
    full_m = metrics["fig6"]

    def steady(segs: list[dict]) -> bool:
        return not any(is_unstable(s["verdict"]) for s in segs)

    def verdicts(fig: str) -> tuple[str, str]:
        return "contact verdict per segment", segment_verdicts(metrics[fig])

    return [
        Claim("Fig. 4", "without TDPC the first contact (450 N/m) is stable",
              *verdicts("fig4"), not is_unstable(none[0]["verdict"])),
        Claim("Fig. 4", "without TDPC the slave bounces on the 2000 N/m wall",
              *verdicts("fig4"), none[1]["verdict"] == "bouncing"),
        Claim("Fig. 5", "standard TDPC: the slave does not bounce", *verdicts("fig5"),
              steady(std)),
        Claim("Fig. 5", "standard TDPC: the damper is highly active in free space",
              "free-space damper RMS force, segment 1", f"{std_rms:.3f} N", std_rms >= 0.5),
        Claim("Fig. 6", "full compensation: the balance never goes negative",
              "min H (extended-full)", f"{full_m['energy_balance_min']:.4f} J",
              full_m["energy_balance_min"] >= 0.0),
        Claim("Fig. 6", "full compensation: the damper never acts",
              "damper energy (extended-full)", f"{full_m['damper_energy']:.4f} J",
              full_m["damper_energy"] == 0.0),
        Claim("Fig. 6", "full compensation: the slave bounces on the 2000 N/m wall",
              *verdicts("fig6"), full[1]["verdict"] == "bouncing"),
        Claim("Fig. 7", "extended TDPC: the slave does not bounce", *verdicts("fig7"),
              steady(ext)),
        Claim("Fig. 7", "extended TDPC stays quiet in free space",
              f"free-space damper RMS, segment 1, vs {QUIET_FRACTION:.0%} of standard's",
              f"{ext_rms:.3f} N vs {QUIET_FRACTION * std_rms:.3f} N",
              ext_rms <= QUIET_FRACTION * std_rms),
        Claim("Fig. 7", "extended TDPC takes less energy than standard in the first contact",
              "damper energy in contact, segment 1 (extended vs standard)",
              f"{e_ext:.4f} J vs {e_std:.4f} J", e_ext < e_std),
    ]


def transparency_markdown(runs: dict[str, Result]) -> list[str]:
    """The transparency cost of each preset: what the operator feels against eq. (13)."""
    lines = ["", "## Transparency cost of each preset", "",
             "Against the ideal chain of eq. (13): force felt by the operator -F_h against "
             "lam F_e, the damper's share of the force felt, position error mu q_m - q_s, and "
             "in contact the stiffness felt against the wall's scaled stiffness mu lam K_e "
             "(both segments: 450 N/m / 2000 N/m).", "",
             "| figure | preset | free: force error RMS [N] | free: damper share | "
             "free: position error RMS [mm] | contact: force error RMS [N] | "
             "contact: damper share | felt / scaled stiffness [N/m] |",
             "|---|---|---|---|---|---|---|---|"]

    def both(segs: list[dict], phase: str, field: str, fmt: str, scale: float = 1.0) -> str:
        return " / ".join("-" if s[phase][field] is None else format(s[phase][field] * scale, fmt)
                          for s in segs)

    for fig, r in runs.items():
        segs = r.metrics["segments"]
        stiffness = " / ".join(
            ("-" if s["contact"]["felt_stiffness"] is None
             else f"{s['contact']['felt_stiffness']:.0f}")
            + f" vs {s['contact']['scaled_wall_stiffness']:.0f}" for s in segs)
        lines.append(
            f"| {fig} | {r.tdpc.preset} | {both(segs, 'free', 'force_tracking_rms', '.3f')} | "
            f"{both(segs, 'free', 'damper_share', '.1%')} | "
            f"{both(segs, 'free', 'position_tracking_rms', '.2f', 1e3)} | "
            f"{both(segs, 'contact', 'force_tracking_rms', '.3f')} | "
            f"{both(segs, 'contact', 'damper_share', '.1%')} | {stiffness} |")
    lines += ["", "The felt stiffness is the least-squares slope of the force felt against the "
              "master position over each segment's contact samples; it includes the master's "
              "inertia and friction, which the operator feels too, and means little where the "
              "contact bounces."]
    return lines


def summary_markdown(claims: list[Claim], extra: list[str] | None = None) -> str:
    lines = [
        "# telepass reproduce: Section VI of Franken et al. (ICRA 2011)",
        "",
        "Each statement of the paper about Figs. 3-7, beside what telepass measured.",
        "",
        "| figure | the paper says | measured | value | holds |",
        "|---|---|---|---|---|",
    ]
    for c in claims:
        lines.append(f"| {c.figure} | {c.statement} | {c.measure} | {c.value} | "
                     f"{'yes' if c.holds else '**no**'} |")
    held = sum(c.holds for c in claims)
    lines += ["", f"{held} of {len(claims)} statements hold.", *(extra or [])]
    return "\n".join(lines) + "\n"


def reproduce(out: Path, formats: tuple[str, ...] = ("png",),
              command: list[str] | None = None) -> list[Claim]:
    """Run Fig. 3 and Figs. 4-7, write figures, metrics.json and summary.md into `out`.

    `command` (the command line; None from Python) is recorded in metrics.json.
    """
    paper = load_scenario("paper")
    labels = {fig: resolve(paper.tdpc, preset).label for fig, preset in FIGURE_PRESETS.items()}
    figures = [f"figure-{name}.{fmt}" for name in ("fig3", "compare") for fmt in formats] + [
        f"figure-{fig}-{labels[fig]}.{fmt}" for fig in FIGURE_PRESETS for fmt in formats]
    directory = OutputDir(out, "reproduce").claim([*figures, "metrics.json", "summary.md"])
    balances = fig3_runs()
    runs = section6_runs()
    for fmt in formats:
        directory.write(f"figure-fig3.{fmt}", lambda p: plot_balances(
            list(balances.values()), list(FIG3_BALANCES.values()), p))
        for fig, result in runs.items():
            directory.write(f"figure-{fig}-{result.tdpc.label}.{fmt}", result.plot)
        directory.write(f"figure-compare.{fmt}", lambda p: plot_compare(
            {r.tdpc.label: r for r in runs.values()}, p))
    claims = fig3_claims(balances) + section6_claims(runs)
    hardware = hardware_runs()
    metrics = provenance.describe({
        "fig3_scenario": provenance.document(next(iter(balances.values())).scenario),
        "fig3": provenance.runs(balances.values()),
        **{fig: {"preset": r.tdpc.preset, **provenance.run_entry(r)} for fig, r in runs.items()},
        "hardware_overrides": CONDITIONS,
        "hardware": {name: provenance.runs(by_preset.values())
                     for name, by_preset in hardware.items()}}, paper, None, command)
    directory.write_text("metrics.json", to_json(metrics))
    directory.write_text("summary.md", summary_markdown(
        claims, transparency_markdown(runs) + hardware_markdown(hardware)
        + ["", "## Bounded Operator (Section VII)", "", operator_sentence(operator_report(
            paper, "continuous"))]))
    directory.finish()
    return claims
