"""Parameter sweeps: grid -> chunks of compiled runs on an executor -> xarray Dataset and CSV.

Each point is the base scenario with the grid's overrides and one TDPC preset; it keeps its
metrics (the `metrics.json` RUN dict, flattened with dotted names) and, if asked, its time
series. Points are numbered in C order of (grid axes..., tdpc) and cut into chunks of a size
that depends only on the number of points, so a resumed sweep finds the same chunks.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from telepass.config.loading import canonical_key, load_scenario
from telepass.config.schema import Scenario
from telepass.errors import ScenarioError
from telepass.io.outputs import OutputDir
from telepass.io.provenance import Overrides, header, netcdf_attrs, preset_options
from telepass.metrics.contact import VERDICTS
from telepass.metrics.summary import flatten, metric_unit, metrics_dict, row_length
from telepass.sim.batch import N_SIGNALS, run_scenarios
from telepass.sim.result import UNITS
from telepass.sim.signals import SIGNALS
from telepass.sim.simulate import plant_substeps
from telepass.studies.robustness import seed_list
from telepass.studies.sweep import memory as sweep_memory
from telepass.studies.sweep.executors import DaskExecutor, LocalExecutor
from telepass.studies.sweep.grid import (
    Point,
    axis_coordinate,
    check_axes,
    check_points,
    grid_points,
    parse_spec,
)
from telepass.studies.sweep.netcdf import open_series, write_netcdf
from telepass.studies.sweep.seeds import DIM, SPREAD_CSV, spread_dataset, write_spread_csv
from telepass.studies.sweep.store import SweepStore

if TYPE_CHECKING:
    import xarray as xr

Progress = Callable[[int, int], None]  # (runs done, runs in all)
OUTPUTS = ["sweep.nc", "sweep.csv"]
MAX_CHUNK = 32


def metric_columns(base: Scenario) -> dict[str, type]:
    """Flattened metric names of a run of `base`, with their types (bool, int, float or str)."""
    zero = metrics_dict(np.zeros(row_length(len(base.environment.segments))), base)
    return {name: type(value) if isinstance(value, bool | int | str) else float
            for name, value in flatten(zero).items()}


def chunk_size(n_points: int) -> int:
    """Runs per chunk: small enough to balance and report progress, large enough to batch."""
    return max(1, min(MAX_CHUNK, math.ceil(n_points / 16)))


@dataclass(frozen=True)
class ChunkTask:
    index: int
    start: int  # flat index of its first point
    base: Scenario
    points: list[Point]
    columns: list[str]
    keep_timeseries: bool


def run_chunk(task: ChunkTask) -> tuple[int, dict[str, np.ndarray]]:
    """Run one chunk (on any executor): metric values (runs x columns) and, if kept, series."""
    scenarios = [(load_scenario(task.base, overrides, "--grid"), preset)
                 for overrides, preset in task.points]
    batch = run_scenarios(scenarios, task.keep_timeseries)
    values = np.empty((len(scenarios), len(task.columns)))
    for r, (sc, _) in enumerate(scenarios):
        flat = flatten(metrics_dict(batch.rows[r], sc))
        values[r] = [encode(flat[c]) for c in task.columns]
    arrays = {"values": values}
    if batch.series is not None:
        arrays["series"] = batch.series
    return task.index, arrays


def chunk_bounds(n_points: int) -> list[tuple[int, int, int]]:
    """(index, first point, points) of each chunk."""
    size = chunk_size(n_points)
    return [(i, start, min(size, n_points - start))
            for i, start in enumerate(range(0, n_points, size))]


def chunk_tasks(base: Scenario, points: list[Point], keep_timeseries: bool) -> list[ChunkTask]:
    columns = list(metric_columns(base))
    return [ChunkTask(i, start, base, points[start:start + n], columns, keep_timeseries)
            for i, start, n in chunk_bounds(len(points))]


def run_points(base: Scenario, points: list[Point], executor=None,
               store: SweepStore | None = None, keep_timeseries: bool = False,
               progress: Progress | None = None) -> dict[str, np.ndarray]:
    """Run every point; returns {"values": (points x columns), "series"?: (points x ...)}.

    With `store` (opened), finished chunks are stored there and those already there are not
    run again; kept time series then stay on disk (`SweepStore.series`) and are not returned.
    """
    tasks = chunk_tasks(base, points, keep_timeseries)
    values = np.empty((len(points), len(metric_columns(base))))
    series = None
    if keep_timeseries and store is None:
        series = np.empty((len(points), N_SIGNALS, base.n_samples + 1))
    finished = set()
    if store is not None:
        for task in tasks:
            found = store.load(store.expected(task.index, task.start, len(task.points)))
            if found is not None:
                values[task.start:task.start + len(task.points)] = found["values"]
                finished.add(task.index)
    done = sum(len(tasks[i].points) for i in finished)
    todo = [task for task in tasks if task.index not in finished]
    if not todo and progress:
        progress(done, len(points))
    if todo:
        with executor or LocalExecutor() as ex:
            if progress:  # once connected: a scheduler that cannot be reached fails first
                progress(done, len(points))
            for index, arrays in ex.map_unordered(run_chunk, todo):
                task = tasks[index]
                rows = slice(task.start, task.start + len(task.points))
                if store is not None:
                    store.save(store.expected(index, task.start, len(task.points)),
                               arrays["values"], arrays.get("series"))
                values[rows] = arrays["values"]
                if series is not None:
                    series[rows] = arrays["series"]
                done += len(task.points)
                if progress:
                    progress(done, len(points))
    return {"values": values} if series is None else {"values": values, "series": series}


def memory_need(base: Scenario, axes: dict[str, list[Any]], presets: list[str], executor,
                keep_timeseries: bool, series_in_memory: bool) -> sweep_memory.Need:
    """The memory the sweep will need (`telepass.studies.sweep.memory`), from the axes alone."""
    n_points = math.prod(len(v) for v in axes.values()) * len(presets)
    variants = itertools.chain([base], (load_scenario(base, {key: value}, "--grid")
                                        for key, values in axes.items() for value in values))
    tables = {(sc.human.setpoint, sc.sample_rate, sc.n_samples, plant_substeps(sc))
              for sc in variants}  # what the set-point table of a run depends on
    executor = executor or LocalExecutor()
    workers = executor.workers if isinstance(executor, LocalExecutor) else 1
    size = chunk_size(n_points)
    return sweep_memory.estimate(
        n_points, len(metric_columns(base)), max(key[2] for key in tables) + 1,
        max(key[3] for key in tables), workers, size, 1 if len(tables) == 1 else size,
        keep_timeseries, series_in_memory)


def sweep(scenario: Scenario | str, grid: dict[str, list[Any] | str],
          tdpc: list[str] | None = None, executor: LocalExecutor | DaskExecutor | None = None,
          out: str | Path | None = None, keep_timeseries: bool = False,
          progress: Progress | None = None, overrides: Overrides = None,
          command: list[str] | None = None, seeds: int = 1) -> xr.Dataset:
    """Sweep `scenario` over the Cartesian product of `grid` and the presets `tdpc`.

    `grid` maps a scenario key to a list of values or a spec string (`"100:10000:20log"`);
    `tdpc` defaults to the scenario's own preset. Returns an xarray Dataset with one dimension
    per grid key and `tdpc` (labelled by `TdpcOptions.label`); with `out`, also writes
    `sweep.nc` and `sweep.csv` there and resumes a sweep that was interrupted. `overrides`
    (as for `load_scenario`) are applied to `scenario` and, with `command` (the command line;
    None from Python), recorded in the outputs (`telepass.io.provenance`).

    A sweep that would need more memory than `telepass.studies.sweep.memory` allows is refused
    before
    any run. With `out` and `keep_timeseries`, the time series go to disk chunk by chunk and
    the returned Dataset reads them lazily from `sweep.nc`; without `out` they are held in
    memory, and a sweep whose series do not fit is refused (pass `out`).

    `seeds` > 1 runs every point over seeds base.seed .. base.seed + seeds - 1, a `seed`
    dimension after the grid keys, and adds per point the seed spread of
    `telepass.studies.sweep.seeds` (its variables in the Dataset, and `sweep-spread.csv`).
    """
    base = load_scenario(scenario, overrides)
    axes = {k: parse_spec(k, v) if isinstance(v, str) else list(v) for k, v in grid.items()}
    seed_values = seed_list(base, seeds)
    seeded = len(seed_values) > 1
    if seeded:
        if any(canonical_key(k) == DIM for k in axes):
            raise ScenarioError("--grid", DIM, "give the seeds with --seeds, not as an axis")
        axes[DIM] = seed_values
    presets = list(tdpc) if tdpc else [base.tdpc.preset]
    check_axes(base, axes, presets)
    if keep_timeseries and ({"duration", "sample_rate"} & set(axes)):
        raise ScenarioError("--keep-timeseries", None, "needs one duration and sample_rate "
                            "for every run (they are swept)")
    sweep_memory.check(memory_need(base, axes, presets, executor, keep_timeseries,
                                   keep_timeseries and out is None), can_stream=out is None)
    points = grid_points(axes, presets)
    check_points(base, points)
    options = preset_options(base, presets)
    labels = {preset: o["label"] for preset, o in options.items()}
    described = {**header(base, overrides, command),
                 "tdpc_options": {o["label"]: o for o in options.values()}}
    manifest = {**described, "grid": axes, "tdpc": presets, "keep_timeseries": keep_timeseries}
    if out is None:
        merged = run_points(base, points, executor, None, keep_timeseries, progress)
        ds = to_dataset(base, axes, list(labels.values()), merged, netcdf_attrs(described))
        return ds.merge(spread_dataset(ds)) if seeded else ds
    target = OutputDir(out, "sweep")
    try:
        outputs = [*OUTPUTS, SPREAD_CSV] if seeded else OUTPUTS
        store = SweepStore(target, manifest, outputs, metric_columns(base),
                           (N_SIGNALS, base.n_samples + 1) if keep_timeseries else None)
        store.open()
        merged = run_points(base, points, executor, store, keep_timeseries, progress)
        ds = to_dataset(base, axes, list(labels.values()), merged, netcdf_attrs(described),
                        base.n_samples + 1 if keep_timeseries else None)
        if seeded:
            spread = spread_dataset(ds)
            ds = ds.merge(spread)
            target.write(SPREAD_CSV, partial(write_spread_csv, spread=spread))
        ds = write_outputs(target, ds, list(axes), points, merged["values"], base, labels,
                           store if keep_timeseries else None)
        target.finish()
    finally:
        target.close()
    return ds


def to_dataset(base: Scenario, axes: dict[str, list[Any]], labels: list[str],
               merged: dict[str, np.ndarray], provenance: dict[str, Any],
               samples: int | None = None) -> xr.Dataset:
    """The Dataset; `labels` name the runs along `tdpc`, `provenance` goes into its attrs;
    `samples`: the length of the `time` axis of series kept elsewhere (on disk)."""
    import xarray as xr

    dims = [*axes, "tdpc"]
    shape = [len(v) for v in axes.values()] + [len(labels)]
    coords: dict[str, Any] = {k: axis_coordinate(v) for k, v in axes.items()}
    coords["tdpc"] = np.asarray(labels)
    data = {}
    for j, (name, kind) in enumerate(metric_columns(base).items()):
        column = merged["values"][:, j].reshape(shape)
        if kind is str:
            array = np.array(VERDICTS)[column.astype(np.int64)]
        else:
            array = column.astype(bool) if kind is bool else (
                column.astype(np.int64) if kind is int else column)
        data[name] = xr.Variable(dims, array, attrs={"units": metric_unit(name)})
    if samples is not None:
        coords["time"] = np.arange(samples) / base.sample_rate
    if "series" in merged:
        n = merged["series"].shape[-1]
        coords["time"] = np.arange(n) / base.sample_rate
        series = merged["series"].reshape([*shape, N_SIGNALS, n])
        for i, name in enumerate(SIGNALS):
            data[name] = xr.Variable([*dims, "time"], series[..., i, :],
                                     attrs={"units": UNITS[name]})
    attrs = {"title": f"telepass sweep of '{base.name}' over {', '.join(dims)}", **provenance}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_outputs(out: OutputDir, ds: xr.Dataset, keys: list[str], points: list[Point],
                  values: np.ndarray, base: Scenario, labels: dict[str, str],
                  store: SweepStore | None = None) -> xr.Dataset:
    """`sweep.nc` (the Dataset, NetCDF-4; with `store`, plus the time series from its chunk
    files) and `sweep.csv` (one row per point, the run's label in the `tdpc` column),
    atomically. Returns the Dataset, with the streamed series read lazily from `sweep.nc`."""
    chunks = None if store is None else store.series(chunk_bounds(len(points)))
    path = out.write("sweep.nc", lambda p: write_netcdf(p, ds, chunks))
    kinds = metric_columns(base)
    header = [*keys, "tdpc", *kinds]

    def write_csv(path: Path) -> None:
        with path.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            for (overrides, preset), row in zip(points, values, strict=True):
                cells = [_cell(v) for v in overrides.values()] + [labels[preset]]
                cells += [_cell(decode(v, kind)) for v, kind in zip(row, kinds.values(),
                                                                    strict=True)]
                writer.writerow(cells)

    out.write("sweep.csv", write_csv)
    return ds if store is None else open_series(path, ds)


def encode(value: Any) -> float:
    """A metric as a float of the values table: verdicts by index, None as NaN."""
    if value is None:
        return math.nan
    return float(VERDICTS.index(value)) if isinstance(value, str) else float(value)


def decode(value: float, kind: type) -> Any:
    """The inverse of `encode` for a column of type `kind`."""
    if math.isnan(value):
        return None
    return VERDICTS[int(value)] if kind is str else kind(value)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)
