"""`telepass run`: simulate a scenario under one or more TDPC presets."""

from __future__ import annotations

import sys
from functools import partial
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.measure import Measurement
from rich.table import Table
from rich.text import Text

from telepass.cli.common import (
    FormatOption,
    SetOption,
    closed_on_error,
    command_line,
    fail,
    figure_formats,
    new_console,
    write_failed,
)
from telepass.errors import ScenarioError
from telepass.io.outdirs import default_out

MAIN_JOB_PRESETS = ["none", "standard", "extended-full", "extended"]


def run(
    ctx: typer.Context,
    scenario: Annotated[str | None, typer.Argument(
        help="Built-in scenario name or TOML file. Default: the paper scenario with the "
             "presets none, standard, extended-full and extended.")] = None,
    tdpc: Annotated[list[str] | None, typer.Option(
        "--tdpc", help="TDPC preset (repeatable). Default: the scenario's own preset.")] = None,
    out: Annotated[Path | None, typer.Option(
        help="Output directory. Default: telepass-out/<scenario name>.")] = None,
    set_: SetOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print metrics.json.")] = False,
    fmt: FormatOption = None,
    seeds: Annotated[int, typer.Option(
        "--seeds", help="Also run seeds seed .. seed+N-1 (channel and sensor noise) and report "
                        "verdict counts and metric spreads per preset.")] = 1,
) -> None:
    """Simulate a scenario: metrics.json, timeseries-<label>.csv, figure-<label>.png and,
    with several presets, figure-compare.png (the presets overlaid)."""
    from telepass.config.dof import require_time_domain
    from telepass.config.loading import load_scenario
    from telepass.config.presets import resolve
    from telepass.io.jsontext import to_json
    from telepass.io.outputs import OutputDir
    from telepass.io.provenance import describe, runs
    from telepass.plotting.runs import plot_compare
    from telepass.plotting.style import Drawing
    from telepass.sim.simulate import simulate
    from telepass.studies.robustness import seed_list

    try:
        formats = figure_formats(fmt)
        sc = load_scenario(scenario or "paper", set_ or [])
        require_time_domain(sc, n_dof=True)
        seed_values = seed_list(sc, seeds)
        presets = tdpc or (MAIN_JOB_PRESETS if scenario is None else [sc.tdpc.preset])
        labels = [resolve(sc.tdpc, p).label for p in presets]  # what each run is called
        directory = out or default_out(sc.name)
        target = OutputDir(directory, "run").claim(
            ["metrics.json", *(f"timeseries-{label}.csv" for label in labels),
             *(f"figure-{label}.{ext}" for label in labels for ext in formats),
             *(f"figure-compare.{ext}" for ext in formats if len(labels) > 1),
             *(name for label in labels for name in _nd_figures(sc, label, formats))])
        # loads matplotlib while the runs are computed
        drawing = Drawing(["telepass.plotting.runs",
                           *(["telepass.plotting.trajectory_nd"] if sc.dof > 1 else [])])
        with closed_on_error(drawing):
            results = {label: simulate(sc, p) for label, p in zip(labels, presets, strict=True)}
            spreads = _seed_spreads(sc, presets, labels, seed_values)
    except ScenarioError as exc:
        raise fail(str(exc), 2) from None
    metrics = describe({"runs": runs(results.values()), **spreads}, sc, set_,
                       command_line(ctx))
    text = to_json(metrics)
    figures = {f"figure-compare.{ext}": partial(plot_compare, results)  # the slowest first
               for ext in formats if len(results) > 1}
    figures.update({f"figure-{label}.{ext}": result.plot
                    for label, result in results.items() for ext in formats})
    for label, result in results.items():
        figures.update({name: partial(draw, result)
                        for name, draw in _nd_figures(sc, label, formats).items()})

    def write_series() -> None:  # while the figures are drawn
        for label, result in results.items():
            target.write(f"timeseries-{label}.csv", result.to_csv)

    try:
        with drawing:
            drawn = drawing.render(figures, meanwhile=write_series)
        for name, data in drawn.items():
            target.write(name, partial(Path.write_bytes, data=data))
        target.write_text("metrics.json", text)
        target.finish()
    except (OSError, ScenarioError) as exc:
        raise write_failed(directory, exc) from None
    if as_json:
        sys.stdout.write(text)
        return
    _print_runs(sc.name, metrics["runs"], directory, metrics.get("seed_spread"))


def _nd_figures(sc, label: str, formats: list[str]) -> dict:
    """{file name: its drawing function} of a dof > 1 run's own figures (none in 1-DOF):
    `trajectory-`, `normal-forces-` and `port-energy-<label>` (`plotting.trajectory_nd`)."""
    if sc.dof == 1:
        return {}
    from telepass.plotting import trajectory_nd as nd

    draws = {"trajectory": nd.plot_trajectory, "normal-forces": nd.plot_normal_forces,
             "port-energy": nd.plot_port_energy}
    return {f"{kind}-{label}.{ext}": draw for kind, draw in draws.items() for ext in formats}


def _seed_spreads(sc, presets: list[str], labels: list[str], seeds: list[int]) -> dict:
    """{"seed_spread": {label: SPREAD}} over `seeds`; {} for the scenario's one seed."""
    from telepass.studies.montecarlo import over_seeds

    if len(seeds) == 1:
        return {}
    found = over_seeds(sc, presets, seeds)
    return {"seed_spread": {label: {"seeds": seeds, **s.to_dict()}
                            for label, s in zip(labels, found, strict=True)}}


def _number(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def _delayed(m: dict) -> bool:
    """A run whose channel is not the ideal one, or whose TDPC balances each port."""
    return m.get("tdpc_options", {}).get("balance") == "per-port" or any(
        d["mean_delay"] or d["lost"] for d in m["channel"].values())


def _contact(segment: dict) -> str:
    """`stable (2)`, `no-contact, 1/1 missed`, `unreached`: a segment's verdict, rebounds and
    the operator's presses the slave missed."""
    text = segment["verdict"] + (f" ({segment['rebounds']})" if segment["rebounds"] else "")
    if segment.get("missed_presses"):
        text += f", {segment['missed_presses']}/{segment['operator_presses']} missed"
    return text


def _stiffness(segment: dict) -> str:
    """`152/169`: the stiffness felt in contact against mu*lam*K_e (`-` without contact or
    where no fit describes it)."""
    contact = segment["contact"]
    if not contact["duration"]:
        return "-"
    return (f"{_number(contact['felt_stiffness'], '.0f')}/"
            f"{contact['scaled_wall_stiffness']:.0f}")


def _free(segment: dict, field: str, fmt: str) -> str:
    """A free-space metric of a segment (`-` where the run has no free-space sample in it)."""
    return _number(segment["free"][field] if segment["free"]["duration"] else None, fmt)


def _print_runs(name: str, runs: dict[str, dict], directory: Path,
                spreads: dict[str, dict] | None = None) -> None:
    table = Table(title=Text(f"telepass run: {name}"), box=box.SIMPLE,
                  caption="per segment (a / b): contact verdict (rebounds; operator presses "
                          "the slave missed), the stiffness felt in contact against the "
                          "ideal mu*lam*K_e (-: no contact, or no fit describes it; "
                          "metrics.json says why), and in free space the RMS error of the force "
                          "felt against lam*F_e and the damper's share of that force; "
                          "generated: the energy controller and channel put into the "
                          "devices beyond what they took out, from the plant's work")
    ports = any(_delayed(m) for m in runs.values())  # the per-port observers matter
    columns = ["run", "contact", "felt/ideal K [N/m]", "force error [N]", "damper share",
               "damper [J]", "generated [J]", "H min..max [J]",
               *(["port margin min [J]", "unpaid [J]"] if ports else []), "diverged"]
    if ports:
        table.caption += ("; each port's observer: its smallest margin (negative: the port "
                          "put out more than it received and was credited, so the chain "
                          "generated that energy there), and the output energy its margin "
                          "did not cover; under two-layer the tanks keep the chain passive "
                          "instead, and the column gives the least tank level (at least 0)")
    for column in columns:
        table.add_column(column, no_wrap=True, justify="left" if column == "run" else "right")
    for preset, m in runs.items():
        segs = m["segments"]
        observers = [_number(m["passivity_margin_min"], ".3g"),
                     _number(m["unpaid_energy"]["master"] + m["unpaid_energy"]["slave"], ".2g")
                     ] if ports else []
        if ports and "tank_level_min" in m:  # two-layer: its tanks, not the observers, act
            observers = [f"tank min {_number(m['tank_level_min'], '.3g')}", "(tanks)"]
        table.add_row(
            Text(preset),
            " / ".join(_contact(s) for s in segs),
            " / ".join(_stiffness(s) for s in segs),
            " / ".join(_free(s, "force_tracking_rms", ".3f") for s in segs),
            " / ".join(_free(s, "damper_share", ".1%") for s in segs),
            _number(m["damper_energy"], ".4f"),
            _number(m["net_generated_energy"], ".3g"),
            f"{_number(m['energy_balance_min'], '.3f')}..{_number(m['energy_balance_max'], '.3f')}",
            *observers,
            f"yes, at {m['diverged_at']:.3f} s" if m["diverged"] else "no",
        )
    console = new_console()
    needed = Measurement.get(console, console.options.update_width(10_000), table).maximum
    if needed > console.width:  # long labels: widen rather than cut them
        console = new_console(needed)
    console.print(table)
    if any("axes" in m for m in runs.values()):
        _print_axes(console, runs)
    if spreads:
        _print_spreads(console, runs, spreads)
    console.print(f"written to {directory}/", highlight=False, markup=False)


def _print_spreads(console, runs: dict[str, dict], spreads: dict[str, dict]) -> None:
    """Per preset: the verdict spread over the seeds and median [min, max] of a few metrics."""
    from telepass.studies.robustness import spread_text

    for label, s in spreads.items():
        seeds = s["seeds"]
        counts = ", ".join(f"{v} {n}" for v, n in s["verdicts"].items())
        console.print(f"{label} over seeds {seeds[0]}..{seeds[-1]}: {s['text']} (segment "
                      f"verdicts: {counts}); median [min, max]:", highlight=False, markup=False)
        m = s["metrics"]
        felt = " / ".join(spread_text(m[f"segments.{i}.contact.felt_stiffness"], ".0f")
                          for i in range(len(runs[label]["segments"])))
        for text in (f"felt K [N/m] {felt}",
                     f"generated [J] {spread_text(m['net_generated_energy'], '.3g')}",
                     f"damper [J] {spread_text(m['damper_energy'], '.4f')}",
                     f"drift RMS [m] {spread_text(m['position_drift_rms'], '.3g')}"):
            console.print(f"  {text}", highlight=False, markup=False)


def _print_axes(console, runs: dict[str, dict]) -> None:
    """A dof > 1 run's per-axis block: per preset the peaks and errors per axis and on the
    norm, each further wall's verdict, and every device limit the run exceeded."""
    def per_axis(m: dict, field: str, scale: float, fmt: str) -> str:
        return " / ".join(_number(None if a[field] is None else scale * a[field], fmt)
                          for a in m["axes"].values())

    for label, m in runs.items():
        names = "/".join(m["axes"])
        norm = m["norm"]
        lines = [f"q_s peak [mm] {per_axis(m, 'q_s_peak', 1e3, '.1f')}, position error RMS "
                 f"[mm] {per_axis(m, 'position_error_rms', 1e3, '.2f')}, F_e peak [N] "
                 f"{per_axis(m, 'F_e_peak', 1.0, '.2f')}",
                 f"norm: |mu q_m - q_s| peak [mm] "
                 f"{_number(_scaled(norm['position_error_peak'], 1e3), '.2f')}, |F_e| peak [N] "
                 f"{_number(norm['F_e_peak'], '.2f')}, slave path [m] "
                 f"{_number(norm['slave_path_length'], '.3f')}"]
        lines += [f"{w['key']} ({w['type']}): {w['verdict']}, {w['press_count']} presses, "
                  f"{w['rebounds']} rebounds, peak {w['peak_force']:.3g} N"
                  for w in m.get("walls", [])]
        for site, entry in (m.get("device_limits") or {}).items():
            over = [key for key, value in entry.items()
                    if isinstance(value, dict) and value["exceeded"]]
            if over:
                lines.append(f"{site} device exceeds its {', '.join(over)} (metrics.json "
                             "device_limits)")
        console.print(f"{label} per axis ({names}):", highlight=False, markup=False)
        for text in lines:
            console.print(f"  {text}", highlight=False, markup=False)


def _scaled(value: float | None, scale: float) -> float | None:
    return None if value is None else scale * value
