"""Command line: parse, call the library, write files, print. Nothing else lives here."""

from __future__ import annotations

import sys
from contextlib import contextmanager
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
from typer.core import TyperGroup

from telepass._version import __version__
from telepass.errors import ScenarioError

# Each command imports what it needs (numpy, numba, pydantic, scipy, matplotlib, xarray, dask)
# when it runs, so `telepass --help` and a bad option answer at once.


class _Group(TyperGroup):
    """The telepass command group; it keeps the argument list as given, for the outputs."""

    def parse_args(self, ctx: typer.Context, args: list[str]) -> list[str]:
        ctx.meta.setdefault("telepass.command", ["telepass", *args])
        return super().parse_args(ctx, args)


def _command(ctx: typer.Context) -> list[str]:
    """`["telepass", *arguments]` of this invocation (the `command` field of the outputs)."""
    return list(ctx.meta["telepass.command"])


app = typer.Typer(cls=_Group, add_completion=False, no_args_is_help=True,
                  help="Passivity-based bilateral telemanipulation: simulate, reproduce, "
                       "design, sweep, complementarity.")
MAIN_JOB_PRESETS = ["none", "standard", "extended-full", "extended"]
FORMATS = ("png", "svg", "pdf")

SetOption = Annotated[list[str] | None, typer.Option(
    "--set", help="Override a scenario field, e.g. controller.kp=3000 (repeatable).")]
FormatOption = Annotated[list[str] | None, typer.Option(
    "--format", help="Figure format: png (default), svg or pdf (repeatable).")]


def _console() -> Console:
    """stdout console, at least 120 columns wide so tables are not truncated in pipes/logs."""
    return Console(width=max(Console().width, 120))


def _fail(message: str, code: int) -> typer.Exit:
    Console(stderr=True, highlight=False, soft_wrap=True).print(
        f"telepass: error: {message}", markup=False)
    return typer.Exit(code)


def _write_failed(directory: Path | None, exc: OSError) -> typer.Exit:
    return _fail(f"{directory}: cannot write output: {exc.strerror or exc}", 1)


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
    from telepass.jsontext import to_json
    from telepass.loading import load_scenario
    from telepass.outputs import OutputDir
    from telepass.provenance import describe, runs
    from telepass.simulate import simulate
    from telepass.tdpc import resolve

    try:
        formats = _formats(fmt)
        sc = load_scenario(scenario or "paper", set_ or [])
        presets = tdpc or (MAIN_JOB_PRESETS if scenario is None else [sc.tdpc.preset])
        labels = [resolve(sc.tdpc, p).label for p in presets]  # what each run is called
        directory = out or Path("telepass-out") / sc.name
        target = OutputDir(directory, "run").claim(
            ["metrics.json", *(f"timeseries-{label}.csv" for label in labels),
             *(f"figure-{label}.{ext}" for label in labels for ext in formats),
             *(f"figure-compare.{ext}" for ext in formats if len(labels) > 1)])
        results = {label: simulate(sc, p) for label, p in zip(labels, presets, strict=True)}
    except ScenarioError as exc:
        raise _fail(str(exc), 2) from None
    metrics = describe({"runs": runs(results.values())}, sc, set_, _command(ctx))
    text = to_json(metrics)
    try:
        from telepass.figure_files import render
        from telepass.plots import plot_compare

        figures = {f"figure-{label}.{ext}": result.plot
                   for label, result in results.items() for ext in formats}
        if len(results) > 1:
            figures.update({f"figure-compare.{ext}": lambda p: plot_compare(results, p)
                            for ext in formats})

        def write_series() -> None:  # while the figures are drawn
            for label, result in results.items():
                target.write(f"timeseries-{label}.csv", result.to_csv)

        for name, data in render(figures, meanwhile=write_series).items():
            target.write(name, lambda p, data=data: p.write_bytes(data))
        target.write_text("metrics.json", text)
        target.finish()
    except OSError as exc:
        raise _write_failed(directory, exc) from None
    if as_json:
        sys.stdout.write(text)
        return
    _print_runs(sc.name, metrics["runs"], directory)


def _number(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def _print_runs(name: str, runs: dict[str, dict], directory: Path) -> None:
    table = Table(title=f"telepass run: {name}", box=box.SIMPLE,
                  caption="per segment (a / b): contact verdict (rebounds), and in free space "
                          "the RMS error of the force felt against lam*F_e and the damper's "
                          "share of that force")
    for column in ("run", "contact", "force error [N]", "damper share", "damper [J]",
                   "H min..max [J]", "diverged"):
        table.add_column(column, no_wrap=True, justify="left" if column == "run" else "right")
    for preset, m in runs.items():
        segs = m["segments"]
        table.add_row(
            preset,
            " / ".join(s["verdict"] + (f" ({s['rebounds']})" if s["rebounds"] else "")
                       for s in segs),
            " / ".join(_number(s["free"]["force_tracking_rms"], ".3f") for s in segs),
            " / ".join(_number(s["free"]["damper_share"], ".1%") for s in segs),
            _number(m["damper_energy"], ".4f"),
            f"{_number(m['energy_balance_min'], '.3f')}..{_number(m['energy_balance_max'], '.3f')}",
            f"yes, at {m['diverged_at']:.3f} s" if m["diverged"] else "no",
        )
    console = _console()
    needed = Measurement.get(console, console.options.update_width(10_000), table).maximum
    if needed > console.width:  # long labels: widen rather than cut them
        console = Console(width=needed)
    console.print(table)
    console.print(f"written to {directory}/", highlight=False)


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
        table.add_row(c.figure, c.statement, c.value, "yes" if c.holds else "NO")
    console = _console()
    console.print(table)
    console.print(f"{sum(c.holds for c in claims)} of {len(claims)} statements hold; "
                  f"written to {out}/", highlight=False)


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
        names = [f"design-{kind}.{ext}" for kind in ("bound", "re-zin", "eta") for ext in formats]
        target = OutputDir(out, "design").claim(names) if out is not None else None
        report = design_report(sc, ke_max, ke_max_source="--ke-max")
    except ScenarioError as exc:
        raise _fail(str(exc), 2) from None
    if target is not None:
        from telepass.design_plots import plot_bound_map, plot_eta, plot_re_zin
        from telepass.figure_files import render

        ke = report["bounded_environment"]["ke_max"]
        figures = {}
        for ext in formats:
            figures[f"design-bound.{ext}"] = lambda p: plot_bound_map(sc, report, p)
            figures[f"design-re-zin.{ext}"] = lambda p: plot_re_zin(sc, ke, p)
            figures[f"design-eta.{ext}"] = lambda p: plot_eta(sc, p)
        try:
            for name, data in render(figures).items():
                target.write(name, lambda p, data=data: p.write_bytes(data))
            target.finish()
        except OSError as exc:
            raise _write_failed(out, exc) from None
    if as_json:
        sys.stdout.write(to_json(describe(report, sc, set_, _command(ctx))))
        return
    _print_design(sc.name, report, out)


def _print_design(name: str, r: dict, out: Path | None) -> None:
    from telepass.analysis.domain import MAX_MU_LAMBDA  # null: every mu*lam up to this passes

    be, ab = r["bounded_environment"], r["absolute_stability"]
    guaranteed = be["guaranteed_ke_max"]
    as_max, bep_max = ("> " + format(MAX_MU_LAMBDA, "g") if x is None else format(x, ".4g")
                       for x in (ab["mu_lambda_max"], be["mu_lambda_max"]))
    lines = [
        f"telepass design: {name}   (mu*lam = {r['mu_lambda']:.4g})",
        f"  two-port passive (Raisbeck):        {'yes' if r['two_port_passive'] else 'no'}",
        f"  absolutely stable (Llewellyn):      {'yes' if ab['stable'] else 'no'}"
        f"   largest mu*lam {as_max}",
        ("  BEP, free space (no wall):          " if be["ke_max"] == 0 else
         f"  BEP, springs up to {be['ke_max']:g} N/m:  ")
        + f"{'passive' if be['passive'] else 'not passive'}   largest mu*lam {bep_max}",
        "  this mu*lam is guaranteed for walls up to "
        + ("every stiffness" if guaranteed is None else f"{guaranteed:.4g} N/m"),
    ]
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
    columns = (TextColumn("{task.description}"), BarColumn(bar_width=24), MofNCompleteColumn(),
               TextColumn("runs"), _RunsPerSecond(), TimeElapsedColumn(), TextColumn("eta"),
               TimeRemainingColumn())
    bar = Progress(*columns, console=Console(stderr=True), transient=False)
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
        directory = out or Path("telepass-out") / f"sweep-{sc.name}"
        executor = make_executor(workers, scheduler)
        with _progress_bar(f"sweep {sc.name}") as progress:  # the sweep applies --set itself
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
                     f"{directory}/sweep.nc and sweep.csv", highlight=False)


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
        directory = out or Path("telepass-out") / f"complementarity-{sc.name}"
        target = OutputDir(directory, "complementarity").claim(
            ["complementarity.json", "summary.md",
             *(f"complementarity-{kind}.{ext}" for kind in ("energy", "map") for ext in formats)])
        executor = make_executor(workers, scheduler)
        with _progress_bar(f"complementarity {sc.name}") as progress:
            report = run_map(sc, ke, mu_lambda, fraction, executor, progress)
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
    except OSError as exc:
        raise _write_failed(directory, exc) from None
    if as_json:
        sys.stdout.write(text)
        return
    _console().print(summary, markup=False, highlight=False)
    _console().print(f"written to {directory}/", highlight=False)


def main() -> None:
    app()
