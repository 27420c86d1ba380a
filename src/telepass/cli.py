"""Command line: parse, call the library, write files, print. Nothing else lives here."""

from __future__ import annotations

import sys
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.console import Console
from rich.measure import Measurement
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text
from typer._click.exceptions import NoArgsIsHelpError, UsageError  # typer 0.29 vendors click
from typer.core import TyperGroup

from telepass._version import __version__
from telepass.errors import ScenarioError
from telepass.outdirs import default_out

# Each command imports what it needs (numpy, pydantic, numba, scipy, matplotlib, dask) when it
# runs, so that `telepass --help` and a mistyped option answer at once.


class _Group(TyperGroup):
    """The telepass command group; it keeps the argument list as given, for the outputs."""

    def parse_args(self, ctx: typer.Context, args: list[str]) -> list[str]:
        ctx.meta.setdefault("telepass.command", ["telepass", *args])
        with _one_line_usage_errors():
            return super().parse_args(ctx, args)

    def invoke(self, ctx: typer.Context):
        with _one_line_usage_errors():  # the command's own arguments are parsed in here
            return super().invoke(ctx)


@contextmanager
def _one_line_usage_errors():
    """A wrong option or argument as one line on stderr with exit 2, as every other user mistake
    (click's own report is a usage line, a hint and a boxed message)."""
    try:
        yield
    except NoArgsIsHelpError:
        raise  # `telepass` alone: the help, as asked for by no_args_is_help
    except UsageError as exc:
        message = exc.format_message()
        if isinstance(exc, typer.BadParameter) and exc.param is not None:
            names = exc.param.opts if exc.param.param_type_name == "option" else [exc.param.name]
            message = f"{'/'.join(names)}: {exc.message}"
        raise _fail(" ".join(message.split()), 2) from None


def _command(ctx: typer.Context) -> list[str]:
    """`["telepass", *arguments]` of this invocation (the `command` field of the outputs)."""
    return list(ctx.meta["telepass.command"])


app = typer.Typer(cls=_Group, add_completion=False, no_args_is_help=True,
                  help="Passivity-based bilateral telemanipulation: simulate, reproduce, "
                       "design, identify, sweep, complementarity, loopback (the real-time loop).")
MAIN_JOB_PRESETS = ["none", "standard", "extended-full", "extended"]
FORMATS = ("png", "svg", "pdf")

SetOption = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a scenario field, e.g. controller.kp=3000 (repeatable).")]
ModelOption = Annotated[str, typer.Option(
    help="Two-port model: continuous (the paper's) or sampled (as the kernel runs it).")]
FormatOption = Annotated[list[str] | None, typer.Option(
    "--format", help="Figure format: png (default), svg or pdf (repeatable).")]


def _console(width: int = 120) -> Console:
    """stdout console, at least `width` columns wide so tables are not truncated in pipes/logs.

    No emoji codes: a user's `:b:` stays text (markup is turned off where user text is shown).
    """
    return Console(width=max(Console().width, width), emoji=False)


def _fail(message: str, code: int) -> typer.Exit:
    Console(stderr=True, highlight=False, soft_wrap=True, emoji=False).print(
        f"telepass: error: {message}", markup=False)
    return typer.Exit(code)


def _write_failed(directory: Path | None, exc: OSError | ScenarioError) -> typer.Exit:
    if isinstance(exc, ScenarioError):  # a foreign file appeared, or a symlink, meanwhile
        return _fail(str(exc), 2)
    return _fail(f"{directory}: cannot write output: {exc.strerror or exc}", 1)


@contextmanager
def _closed_on_error(resource):
    """`resource.close()` if the block raises (a Drawing's helper is not left waiting)."""
    try:
        yield
    except BaseException:
        if resource is not None:
            resource.close()
        raise


def _formats(formats: list[str] | None) -> tuple[str, ...]:
    chosen = tuple(formats or ["png"])
    for fmt in chosen:
        if fmt not in FORMATS:
            raise ScenarioError("--format", None, f"unknown figure format {fmt!r} "
                                f"(choose from {', '.join(FORMATS)})")
    return chosen


def _print_version(value: bool) -> None:
    if value:
        print(f"telepass {__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: Annotated[bool, typer.Option(
        "--version", callback=_print_version, is_eager=True,
        help="Print the telepass version and exit.")] = False) -> None:
    pass


@app.command()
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
) -> None:
    """Simulate a scenario: metrics.json, timeseries-<label>.csv, figure-<label>.png and,
    with several presets, figure-compare.png (the presets overlaid)."""
    from telepass.figures import Drawing
    from telepass.jsontext import to_json
    from telepass.loading import load_scenario
    from telepass.outputs import OutputDir
    from telepass.plots import plot_compare
    from telepass.provenance import describe, runs
    from telepass.simulate import simulate
    from telepass.tdpc import resolve

    try:
        formats = _formats(fmt)
        sc = load_scenario(scenario or "paper", set_ or [])
        presets = tdpc or (MAIN_JOB_PRESETS if scenario is None else [sc.tdpc.preset])
        labels = [resolve(sc.tdpc, p).label for p in presets]  # what each run is called
        directory = out or default_out(sc.name)
        target = OutputDir(directory, "run").claim(
            ["metrics.json", *(f"timeseries-{label}.csv" for label in labels),
             *(f"figure-{label}.{ext}" for label in labels for ext in formats),
             *(f"figure-compare.{ext}" for ext in formats if len(labels) > 1)])
        drawing = Drawing(["telepass.plots"])  # loads matplotlib while the runs are computed
        with _closed_on_error(drawing):
            results = {label: simulate(sc, p) for label, p in zip(labels, presets, strict=True)}
    except ScenarioError as exc:
        raise _fail(str(exc), 2) from None
    metrics = describe({"runs": runs(results.values())}, sc, set_, _command(ctx))
    text = to_json(metrics)
    figures = {f"figure-compare.{ext}": partial(plot_compare, results)  # the slowest first
               for ext in formats if len(results) > 1}
    figures.update({f"figure-{label}.{ext}": result.plot
                    for label, result in results.items() for ext in formats})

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
        raise _write_failed(directory, exc) from None
    if as_json:
        sys.stdout.write(text)
        return
    _print_runs(sc.name, metrics["runs"], directory)


def _number(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def _delayed(m: dict) -> bool:
    """A run whose channel is not the ideal one, or whose TDPC balances each port."""
    return m.get("tdpc_options", {}).get("balance") == "per-port" or any(
        d["mean_delay"] or d["lost"] for d in m["channel"].values())


def _print_runs(name: str, runs: dict[str, dict], directory: Path) -> None:
    table = Table(title=Text(f"telepass run: {name}"), box=box.SIMPLE,
                  caption="per segment (a / b): contact verdict (rebounds), and in free space "
                          "the RMS error of the force felt against lam*F_e and the damper's "
                          "share of that force")
    ports = any(_delayed(m) for m in runs.values())  # the per-port observers matter
    columns = ["run", "contact", "force error [N]", "damper share", "damper [J]",
               "H min..max [J]", *(["port margin min [J]", "unpaid [J]"] if ports else []),
               "diverged"]
    if ports:
        table.caption += ("; each port's observer: its smallest margin, and the output energy "
                          "its margin did not cover")
    for column in columns:
        table.add_column(column, no_wrap=True, justify="left" if column == "run" else "right")
    for preset, m in runs.items():
        segs = m["segments"]
        observers = [_number(m["passivity_margin_min"], ".3g"),
                     _number(m["unpaid_energy"]["master"] + m["unpaid_energy"]["slave"], ".2g")
                     ] if ports else []
        table.add_row(
            Text(preset),
            " / ".join(s["verdict"] + (f" ({s['rebounds']})" if s["rebounds"] else "")
                       for s in segs),
            " / ".join(_number(s["free"]["force_tracking_rms"], ".3f") for s in segs),
            " / ".join(_number(s["free"]["damper_share"], ".1%") for s in segs),
            _number(m["damper_energy"], ".4f"),
            f"{_number(m['energy_balance_min'], '.3f')}..{_number(m['energy_balance_max'], '.3f')}",
            *observers,
            f"yes, at {m['diverged_at']:.3f} s" if m["diverged"] else "no",
        )
    console = _console()
    needed = Measurement.get(console, console.options.update_width(10_000), table).maximum
    if needed > console.width:  # long labels: widen rather than cut them
        console = _console(needed)
    console.print(table)
    console.print(f"written to {directory}/", highlight=False, markup=False)


@app.command()
def reproduce(
    ctx: typer.Context,
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("telepass-out/reproduce"),
    fmt: FormatOption = None,
) -> None:
    """Reproduce Section VI (Figs. 3-7): figures, metrics.json and summary.md."""
    from telepass.reproduce import reproduce as run_reproduce

    try:
        claims = run_reproduce(out, _formats(fmt), _command(ctx))
    except ScenarioError as exc:
        raise _fail(str(exc), 2) from None
    except OSError as exc:
        raise _write_failed(out, exc) from None
    table = Table(title="telepass reproduce: Section VI")
    for column in ("figure", "the paper says", "measured", "holds"):
        table.add_column(column)
    for c in claims:
        table.add_row(Text(c.figure), Text(c.statement), Text(c.value),
                      "yes" if c.holds else "NO")
    console = _console()
    console.print(table)
    console.print(f"{sum(c.holds for c in claims)} of {len(claims)} statements hold; "
                  f"written to {out}/", highlight=False, markup=False)


@app.command()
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
    from telepass.analysis.design import design_report
    from telepass.jsontext import to_json
    from telepass.loading import load_scenario
    from telepass.outputs import OutputDir
    from telepass.provenance import describe

    try:
        formats = _formats(fmt)
        sc = load_scenario(scenario, set_ or [])
        names = [f"design-{kind}.{ext}" for kind in ("bound", "re-zin", "eta", "transparency")
                 for ext in formats]
        target = OutputDir(out, "design").claim(names) if out is not None else None
        drawing = None
        if target is not None:
            from telepass.figures import Drawing

            drawing = Drawing(["telepass.design_plots"])  # while the report is computed
        with _closed_on_error(drawing):
            report = design_report(sc, ke_max, model)
    except ScenarioError as exc:
        raise _fail(str(exc), 2) from None
    if target is not None:
        from telepass.design_plots import plot_bound_map, plot_eta, plot_re_zin, plot_transparency

        ke = report["bounded_environment"]["ke_max"]
        figures = {}
        for ext in formats:  # the slowest first
            figures[f"design-transparency.{ext}"] = partial(plot_transparency, sc, ke,
                                                             model=model)
            figures[f"design-bound.{ext}"] = partial(plot_bound_map, sc, report)
            figures[f"design-re-zin.{ext}"] = partial(plot_re_zin, sc, ke, model=model)
            figures[f"design-eta.{ext}"] = partial(plot_eta, sc, model=model)
        try:
            with drawing:
                drawn = drawing.render(figures)
            for name, data in drawn.items():
                target.write(name, partial(Path.write_bytes, data=data))
            target.finish()
        except (OSError, ScenarioError) as exc:
            raise _write_failed(out, exc) from None
    if as_json:
        sys.stdout.write(to_json(describe(report, sc, set_, _command(ctx))))
        return
    _print_design(sc.name, report, out)


def _channel_line(channel: dict | None) -> list[str]:
    """The delays the model used, when there are any (`design --json`'s `channel`)."""
    if not channel or not any(channel[d]["modelled_delay"] for d in ("forward", "backward")):
        return []
    ms = {d: channel[d]["modelled_delay"] * 1e3 for d in ("forward", "backward")}
    return [f"  channel delays modelled: {ms['forward']:g} ms forward, {ms['backward']:g} ms "
            "backward (the constant part; jitter and loss are not in the model)"]


def _print_design(name: str, r: dict, out: Path | None) -> None:
    be, ab = r["bounded_environment"], r["absolute_stability"]
    guaranteed = be["guaranteed_ke_max"]
    as_max = "none" if ab["mu_lambda_max"] is None else f"{ab['mu_lambda_max']:.4f}"
    bep_max = "unbounded" if be["mu_lambda_max"] is None else f"{be['mu_lambda_max']:.4f}"
    lines = [
        f"telepass design: {name}   (mu*lam = {r['mu_lambda']:.4g}, {r['model']} model)",
        *_channel_line(r.get("channel")),
        f"  two-port passive (Raisbeck):        {'yes' if r['two_port_passive'] else 'no'}",
        f"  absolutely stable (Llewellyn):      {'yes' if ab['stable'] else 'no'}"
        f"   largest mu*lam {as_max}",
        f"  BEP, springs up to {be['ke_max']:g} N/m:  "
        f"{'passive' if be['passive'] else 'not passive'}   largest mu*lam {bep_max}",
        "  this mu*lam is guaranteed for walls up to "
        + ("every stiffness" if guaranteed is None else f"{guaranteed:.4g} N/m"),
    ]
    if "bounded_operator" in r:
        bo, bi = r["bounded_operator"], r["bounded_impedance_stability"]
        need = bo["min_operator_damping"]
        bo_max = bo.get("mu_lambda_max")
        lines.append(f"  Bounded Operator, human b_h = {bo['human_damping']:g} Ns/m: "
                     f"{'passive' if bo['passive'] else 'not passive'}   needs b_h >= "
                     + ("(none passes)" if need is None else f"{need:.4g} Ns/m")
                     + ("" if bo_max is None else f"   largest mu*lam {bo_max:.4f}"))
        bi_max = "none" if bi["mu_lambda_max"] is None else f"{bi['mu_lambda_max']:.4f}"
        lines.append(f"  bounded-impedance AS (b_h >= {bi['human_damping']:g}): "
                     f"{'yes' if bi['stable'] else 'no'}   largest mu*lam {bi_max}")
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
    if out is not None:
        lines.append(f"figures written to {out}/")
    _console().print("\n".join(lines), highlight=False, markup=False)


class _RunsPerSecond(ProgressColumn):
    def render(self, task: Task) -> Text:
        speed = task.finished_speed or task.speed
        return Text(f"{speed:.0f} runs/s" if speed else "- runs/s")


@contextmanager
def _progress_bar(label: str):
    """A rich progress bar on stderr; yields the (done, total) callback the library calls.

    The bar starts at the first call, so input errors found before any run print alone.
    """
    columns = (TextColumn("{task.description}", markup=False), BarColumn(bar_width=24),
               MofNCompleteColumn(), TextColumn("runs"), _RunsPerSecond(), TimeElapsedColumn(),
               TextColumn("eta"), TimeRemainingColumn())
    bar = Progress(*columns, console=Console(stderr=True, emoji=False), transient=False)
    task: list[TaskID] = []

    def update(done: int, total: int) -> None:
        if not task:  # the first call also reports what an earlier, interrupted run did
            bar.start()
            note = f" ({done} resumed)" if done else ""
            task.append(bar.add_task(label + note, total=total, completed=done))
        else:
            bar.update(task[0], completed=done)

    try:
        yield update
    finally:
        if task:
            bar.stop()


ExecutorOptions = (
    Annotated[int | None, typer.Option(
        "--workers", help="Local worker threads (default: one per core).")],
    Annotated[str | None, typer.Option(
        "--scheduler", help="Dask scheduler: tcp://host:port, or local:N to start N local "
                            "worker processes.")],
)


@app.command()
def sweep(
    ctx: typer.Context,
    scenario: Annotated[str, typer.Argument(help="Built-in scenario name or TOML file.")] = "paper",
    grid: Annotated[list[str] | None, typer.Option(
        "--grid", help="KEY=SPEC with SPEC start:stop:count, start:stop:countlog or a,b,c "
                       "(repeatable: Cartesian product).")] = None,
    tdpc: Annotated[list[str] | None, typer.Option(
        "--tdpc", help="TDPC preset axis (repeatable). Default: the scenario's preset.")] = None,
    out: Annotated[Path | None, typer.Option(
        help="Output directory (sweep.nc, sweep.csv, finished chunks). "
             "Default: telepass-out/sweep-<scenario name>.")] = None,
    workers: ExecutorOptions[0] = None,
    scheduler: ExecutorOptions[1] = None,
    keep_timeseries: Annotated[bool, typer.Option(
        "--keep-timeseries", help="Also keep every run's time series in sweep.nc.")] = False,
    set_: SetOption = None,
) -> None:
    """Sweep scenario fields over a grid: metrics of every run in sweep.nc and sweep.csv.

    An interrupted sweep, started again with the same command, runs only what is missing.
    """
    from telepass.executors import make_executor
    from telepass.grid import parse_grid
    from telepass.loading import load_scenario
    from telepass.sweeps import sweep as run_sweep

    directory = out
    try:
        if not grid:
            raise ScenarioError("--grid", None, "give at least one KEY=SPEC")
        axes = parse_grid(grid)
        sc = load_scenario(scenario, set_ or [])
        directory = out or default_out(sc.name, "sweep-")
        executor = make_executor(workers, scheduler)
        # connected before the sweep makes DIR: an unreachable scheduler leaves nothing
        with executor, _progress_bar(f"sweep {sc.name}") as progress:  # it applies --set
            ds = run_sweep(scenario, axes, tdpc, executor=executor, out=directory,
                           keep_timeseries=keep_timeseries, progress=progress,
                           overrides=set_ or [], command=_command(ctx))
    except ScenarioError as exc:
        raise _fail(str(exc), 2) from None
    except OSError as exc:
        raise _write_failed(directory, exc) from None
    except KeyboardInterrupt:
        raise _fail(f"interrupted; finished chunks are kept in {directory}/, run the same "
                    "command again to finish", 130) from None
    n = int(ds["diverged"].size)
    diverged = int(ds["diverged"].sum())
    _console().print(f"{n} runs ({executor!r}), {diverged} diverged; written to "
                     f"{directory}/sweep.nc and sweep.csv", highlight=False, markup=False)


@app.command()
def complementarity(
    ctx: typer.Context,
    scenario: Annotated[str, typer.Argument(help="Built-in scenario name or TOML file.")] = "paper",
    ke: Annotated[str | None, typer.Option(
        "--ke", help="Wall stiffnesses [N/m], a SPEC as in sweep --grid. "
                     "Default: 100:10000:40log.")] = None,
    mu_lambda: Annotated[str | None, typer.Option(
        "--mu-lambda", help="mu*lam values of the map (lam varied, mu kept). "
                            "Default: 0.05:5:40log.")] = None,
    fraction: Annotated[float, typer.Option(
        help="extended counts as active above this fraction of standard's damper energy.")
    ] = 0.01,
    out: Annotated[Path | None, typer.Option(
        help="Output directory. Default: telepass-out/complementarity-<scenario name>.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print complementarity.json.")] = False,
    workers: ExecutorOptions[0] = None,
    scheduler: ExecutorOptions[1] = None,
    set_: SetOption = None,
    fmt: FormatOption = None,
    model: ModelOption = "continuous",
) -> None:
    """Where the FD design guarantees and where the TDPC must act: JSON, 2 figures, summary."""
    from telepass.complementarity import complementarity as run_map
    from telepass.complementarity import summary_markdown
    from telepass.complementarity_plots import plot_energy, plot_map
    from telepass.executors import make_executor
    from telepass.jsontext import to_json
    from telepass.loading import load_scenario
    from telepass.outputs import OutputDir
    from telepass.provenance import describe

    directory = out
    try:
        formats = _formats(fmt)
        sc = load_scenario(scenario, set_ or [])
        directory = out or default_out(sc.name, "complementarity-")
        target = OutputDir(directory, "complementarity").claim(
            ["complementarity.json", "summary.md",
             *(f"complementarity-{kind}.{ext}" for kind in ("energy", "map") for ext in formats)])
        executor = make_executor(workers, scheduler)
        with executor, _progress_bar(f"complementarity {sc.name}") as progress:
            report = run_map(sc, ke, mu_lambda, fraction, executor, progress, model)
    except ScenarioError as exc:
        raise _fail(str(exc), 2) from None
    except KeyboardInterrupt:
        raise _fail("interrupted", 130) from None
    text = to_json(describe(report, sc, set_, _command(ctx)))
    summary = summary_markdown(report)
    try:
        for ext in formats:
            for kind, plot in (("energy", plot_energy), ("map", plot_map)):
                target.write(f"complementarity-{kind}.{ext}", lambda p, plot=plot: plot(report, p))
        target.write_text("summary.md", summary)
        target.write_text("complementarity.json", text)
        target.finish()
    except (OSError, ScenarioError) as exc:
        raise _write_failed(directory, exc) from None
    if as_json:
        sys.stdout.write(text)
        return
    _console().print(summary, markup=False, highlight=False)
    _console().print(f"written to {directory}/", highlight=False, markup=False)


from telepass.identify_cmd import identify_command  # noqa: E402  (registered after the helpers)

app.command("identify")(identify_command)

from telepass.loopback_cmd import loopback_command  # noqa: E402

app.command("loopback")(loopback_command)


def main() -> None:
    app()
