"""`telepass sweep`: a scenario over a parameter grid."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from telepass.cli.common import (
    ExecutorOptions,
    SetOption,
    command_line,
    fail,
    new_console,
    progress_bar,
    write_failed,
)
from telepass.errors import ScenarioError
from telepass.io.outdirs import default_out


def sweep(
    ctx: typer.Context,
    scenario: Annotated[str, typer.Argument(help="Built-in scenario name or TOML file.")] = "paper",
    grid: Annotated[list[str] | None, typer.Option(
        "--grid", help="KEY=SPEC with SPEC start:stop:count, start:stop:countlog or a,b,c "
                       "(repeatable: Cartesian product); a value may be a TOML array, whose "
                       "commas do not split: environment.wall_normal=[0.6,0.8,0],[1,0,0].")] = None,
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
    seeds: Annotated[int, typer.Option(
        "--seeds", help="Run each point over seeds seed .. seed+N-1 (a seed dimension) and "
                        "write verdict counts and metric spreads per point "
                        "(sweep-spread.csv).")] = 1,
) -> None:
    """Sweep scenario fields over a grid: metrics of every run in sweep.nc and sweep.csv.

    An interrupted sweep, started again with the same command, runs only what is missing.
    """
    from telepass.config.dof import require_paper_wall_only, require_time_domain
    from telepass.config.loading import load_scenario
    from telepass.studies.sweep.executors import make_executor
    from telepass.studies.sweep.grid import parse_grid
    from telepass.studies.sweep.run import sweep as run_sweep

    directory = out
    try:
        if not grid:
            raise ScenarioError("--grid", None, "give at least one KEY=SPEC")
        axes = parse_grid(grid)
        sc = load_scenario(scenario, set_ or [])
        require_time_domain(sc)
        require_paper_wall_only(sc, "batch")  # before DIR is made
        directory = out or default_out(sc.name, "sweep-")
        executor = make_executor(workers, scheduler)
        # connected before the sweep makes DIR: an unreachable scheduler leaves nothing
        with executor, progress_bar(f"sweep {sc.name}") as progress:  # it applies --set
            ds = run_sweep(scenario, axes, tdpc, executor=executor, out=directory,
                           keep_timeseries=keep_timeseries, progress=progress,
                           overrides=set_ or [], command=command_line(ctx), seeds=seeds)
    except ScenarioError as exc:
        raise fail(str(exc), 2) from None
    except OSError as exc:
        raise write_failed(directory, exc) from None
    except KeyboardInterrupt:
        raise fail(f"interrupted; finished chunks are kept in {directory}/, run the same "
                    "command again to finish", 130) from None
    n = int(ds["diverged"].size)
    diverged = int(ds["diverged"].sum())
    spread = ", sweep-spread.csv" if "stable_runs" in ds else ""
    new_console().print(f"{n} runs ({executor!r}), {diverged} diverged; written to "
                     f"{directory}/sweep.nc, sweep.csv{spread}", highlight=False, markup=False)
