"""`telepass design`: the frequency-domain design report of a scenario."""

from __future__ import annotations

import sys
import textwrap
from functools import partial
from pathlib import Path
from typing import Annotated

import typer

from telepass.cli.common import (
    FormatOption,
    ModelOption,
    SetOption,
    closed_on_error,
    command_line,
    fail,
    figure_formats,
    new_console,
    write_failed,
)
from telepass.errors import ScenarioError


def design(
    ctx: typer.Context,
    scenario: Annotated[str, typer.Argument(help="Built-in scenario name or TOML file.")] = "paper",
    ke_max: Annotated[float | None, typer.Option(
        "--ke-max", help="Largest environment stiffness [N/m]. Default: the stiffest segment.")
    ] = None,
    set_: SetOption = None,
    out: Annotated[Path | None, typer.Option(help="Write figures (PNG) into this directory.")
                   ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
    fmt: FormatOption = None,
    model: ModelOption = "continuous",
) -> None:
    """Frequency-domain design: two-port passivity, absolute stability, bounded environment."""
    from telepass.analysis.reports import DesignReport
    from telepass.config.loading import load_scenario
    from telepass.io.jsontext import to_json
    from telepass.io.outputs import OutputDir
    from telepass.io.provenance import describe

    try:
        formats = figure_formats(fmt)
        sc = load_scenario(scenario, set_ or [])
        names = [f"design-{kind}.{ext}" for kind in ("bound", "re-zin", "eta", "transparency")
                 for ext in formats]
        target = OutputDir(out, "design").claim(names) if out is not None else None
        drawing = None
        if target is not None:
            from telepass.plotting.style import Drawing

            drawing = Drawing(["telepass.plotting.design"])  # while the report is computed
        with closed_on_error(drawing):
            made = DesignReport.of(sc, ke_max, model)
        report, fd = made.to_dict(), made.scenario  # dof > 1: fd is the chain along the normal
    except ScenarioError as exc:
        raise fail(str(exc), 2) from None
    if target is not None:
        from telepass.plotting.design import (
            plot_bound_map,
            plot_eta,
            plot_re_zin,
            plot_transparency,
        )

        ke = report["bounded_environment"]["ke_max"]
        figures = {}
        for ext in formats:  # the slowest first
            figures[f"design-transparency.{ext}"] = partial(plot_transparency, fd, ke,
                                                             model=model)
            figures[f"design-bound.{ext}"] = partial(plot_bound_map, fd, report)
            figures[f"design-re-zin.{ext}"] = partial(plot_re_zin, fd, ke, model=model)
            figures[f"design-eta.{ext}"] = partial(plot_eta, fd, model=model)
        try:
            with drawing:
                drawn = drawing.render(figures)
            for name, data in drawn.items():
                target.write(name, partial(Path.write_bytes, data=data))
            target.finish()
        except (OSError, ScenarioError) as exc:
            raise write_failed(out, exc) from None
    if as_json:
        sys.stdout.write(to_json(describe(report, sc, set_, command_line(ctx))))
        return
    _print_design(sc.name, report, out)


def _channel_line(channel: dict | None) -> list[str]:
    """The delays the model used, when there are any (`design --json`'s `channel`)."""
    if not channel or not any(channel[d]["modelled_delay"] for d in ("forward", "backward")):
        return []
    ms = {d: channel[d]["modelled_delay"] * 1e3 for d in ("forward", "backward")}
    return [f"  channel delays modelled: {ms['forward']:g} ms forward, {ms['backward']:g} ms "
            "backward (the constant part; jitter and loss are not in the model)"]


def _delay_lines(margins: dict | None) -> list[str]:
    """Each criterion's largest one-way delay (`design --json`'s `delay_margins`)."""
    if not margins:
        return []
    names = {"two_port_passivity": "two-port passive", "absolute_stability": "absolutely stable",
             "bounded_environment": "BEP"}
    parts = []
    for key, name in names.items():
        e = margins.get(key)
        if e is None:
            continue
        if e["delay_max"] is not None:
            text = f"{e['delay_max'] * 1e3:g} ms"
        elif e["bracket"]:
            text = f"beyond {margins['horizon'] * 1e3:g} ms"
        elif e.get("reason", "").startswith("not computed"):
            text = "not computed"
        else:
            text = "none"
        if e["holds_again"]:
            text += f" (holds again from {e['holds_again'][0][0] * 1e3:g} ms)"
        parts.append(f"{name} {text}")
    return [f"  largest one-way delay (and every shorter), scanned to "
            f"{margins['horizon'] * 1e3:g} ms: " + "; ".join(parts)]


def _bound(value: float | None, search: dict | None, unit: str = "", upper: str = "beyond",
           lower: str = "none") -> str:
    """A searched bound as printed: the number, or what the search found at its bracket."""
    if value is not None:
        return f"{value:.4g}{unit}"
    if (search or {}).get("bracket") == "upper":
        return f"{upper} {search['range'][1]:g}{unit} (the top of the search)"
    return lower


def _reasons(r: dict) -> list[str]:
    """One line per search that found none, or a criterion not monotone, with its reason (a
    search that still passes at its top says so on its own line)."""
    lines = []
    for section in ("absolute_stability", "bounded_environment", "bounded_operator",
                    "bounded_impedance_stability"):
        for key, entry in r.get(section, {}).items():
            if not key.endswith("_search") or not entry["reason"]:
                continue
            none = entry["bracket"] == "lower" or key == "min_operator_damping_search"
            if none or entry["holds_from"] is not None:
                text = (f"{section}.{key[:-len('_search')]}: " + ("none, " if none else "")
                        + entry["reason"])
                lines.append(textwrap.fill(text, 100, initial_indent="    ",
                                           subsequent_indent="      "))
    return lines


def _axes_line(axes: dict | None) -> list[str]:
    """dof > 1: which direction the answer is for (`design --json`'s `axes`)."""
    if not axes:
        return []
    v = axes["along_normal"]
    normal = ", ".join(f"{x:.4g}" for x in axes["normal"])
    return [f"  {axes['dof']} DOF: the answer is along the wall's normal [{normal}]; free space "
            f"along the other {'axis' if axes['dof'] == 2 else '2 axes'}",
            f"    along the normal: master {v['master.mass']:.4g} kg, "
            f"{v['master.damping']:.4g} Ns/m; slave {v['slave.mass']:.4g} kg, "
            f"{v['slave.damping']:.4g} Ns/m",
            f"    the controller's gains of axis {axes['controller_axis']}"]


def _print_design(name: str, r: dict, out: Path | None) -> None:
    be, ab = r["bounded_environment"], r["absolute_stability"]
    as_max = _bound(ab["mu_lambda_max"], ab.get("mu_lambda_max_search"))
    bep_max = _bound(be["mu_lambda_max"], be.get("mu_lambda_max_search"))
    guaranteed = _bound(be["guaranteed_ke_max"], be.get("guaranteed_ke_max_search"), " N/m",
                        "every wall up to", "no wall")
    lines = [
        f"telepass design: {name}   (mu*lam = {r['mu_lambda']:.4g}, {r['model']} model)",
        *_channel_line(r.get("channel")),
        *_axes_line(r.get("axes")),
        f"  two-port passive (Raisbeck):        {'yes' if r['two_port_passive'] else 'no'}",
        f"  absolutely stable (Llewellyn):      {'yes' if ab['stable'] else 'no'}"
        f"   largest mu*lam {as_max}",
        f"  BEP, springs up to {be['ke_max']:g} N/m:  "
        f"{'passive' if be['passive'] else 'not passive'}   largest mu*lam {bep_max}",
        "  this mu*lam is guaranteed for "
        + (guaranteed if guaranteed.startswith(("every", "no ")) else f"walls up to {guaranteed}"),
    ]
    if "bounded_operator" in r:
        bo, bi = r["bounded_operator"], r["bounded_impedance_stability"]
        need = bo["min_operator_damping"]
        bo_max = bo.get("mu_lambda_max")
        lines.append(f"  Bounded Operator, human b_h = {bo['human_damping']:g} Ns/m: "
                     f"{'passive' if bo['passive'] else 'not passive'}   "
                     + ("no b_h passes" if need is None else f"needs b_h >= {need:.4g} Ns/m")
                     + "   largest mu*lam " + _bound(bo_max, bo.get("mu_lambda_max_search")))
        lines.append(f"  bounded-impedance AS (b_h >= {bi['human_damping']:g}): "
                     f"{'yes' if bi['stable'] else 'no'}   largest mu*lam "
                     + _bound(bi["mu_lambda_max"], bi.get("mu_lambda_max_search")))
    if "transparency" in r:
        t = r["transparency"]
        lines.append(f"  transparency on {t['stiffness']:g} N/m: Z-width {t['z_width']:.3f} "
                     f"decades, |Z_t/Z_e| {t['ratio_low']:.3g} at 0.1 Hz (ideal "
                     f"{t['ideal_ratio']:.3g})")
    for port in r.get("sampled_passivity", []):
        lines.append(f"  sampled {port['port']} loop (Colgate): needs "
                     f"{port['required_damping']:.4g} Ns/m, has {port['physical_damping']:.4g}: "
                     + ("passive" if port["passive"] else
                        f"not passive near {port['worst_frequency']:.4g} Hz"))
    lines += _delay_lines(r.get("delay_margins"))
    none = _reasons(r)
    if none:
        lines += ["  search notes (see <field>_search in --json):", *none]
    if out is not None:
        lines.append(f"figures written to {out}/")
    new_console().print("\n".join(lines), highlight=False, markup=False)
