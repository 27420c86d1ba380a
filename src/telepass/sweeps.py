"""Parameter sweeps: grid -> chunks of compiled runs on an executor -> xarray Dataset and CSV.

Each point is the base scenario with the grid's overrides and one TDPC preset; it keeps its
metrics (the `metrics.json` RUN dict, flattened with dotted names) and, if asked, its time
series. Points are numbered in C order of (grid axes..., tdpc) and cut into chunks of a size
that depends only on the number of points, so a resumed sweep finds the same chunks.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from telepass.batch import N_SIGNALS, run_scenarios
from telepass.contact import VERDICTS
from telepass.errors import ScenarioError
from telepass.executors import DaskExecutor, LocalExecutor
from telepass.grid import Point, check_axes, check_points, grid_points, parse_spec
from telepass.kernel import SIGNALS
from telepass.loading import load_scenario
from telepass.metrics import flatten, metric_unit, metrics_dict, row_length
from telepass.outputs import OutputDir
from telepass.provenance import Overrides, header, netcdf_attrs, preset_options
from telepass.result import UNITS
from telepass.scenario import Scenario
from telepass.sweep_store import SweepStore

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


def run_points(base: Scenario, points: list[Point], executor=None,
               out: OutputDir | None = None, manifest: dict[str, Any] | None = None,
               keep_timeseries: bool = False,
               progress: Progress | None = None) -> dict[str, np.ndarray]:
    """Run every point; returns {"values": (points x columns), "series"?: (points x ...)}.

    With `out`, finished chunks are stored there and those already there are not run again.
    """
    columns = list(metric_columns(base))
    size = chunk_size(len(points))
    tasks = [ChunkTask(i, base, points[start:start + size], columns, keep_timeseries)
             for i, start in enumerate(range(0, len(points), size))]
    results: dict[int, dict[str, np.ndarray]] = {}
    store = None
    if out is not None:
        store = SweepStore(out, manifest or {}, OUTPUTS)
        store.open()
        for task in tasks:
            found = store.load(task.index, len(task.points), len(columns))
            if found is not None and ("series" in found) == keep_timeseries:
                results[task.index] = found
    done = sum(len(tasks[i].points) for i in results)
    todo = [task for task in tasks if task.index not in results]
    if not todo and progress:
        progress(done, len(points))
    if todo:
        with executor or LocalExecutor() as ex:
            if progress:  # once connected: a scheduler that cannot be reached fails first
                progress(done, len(points))
            for index, arrays in ex.map_unordered(run_chunk, todo):
                if store is not None:
                    store.save(index, arrays)
                results[index] = arrays
                done += len(tasks[index].points)
                if progress:
                    progress(done, len(points))
    ordered = [results[t.index] for t in tasks]
    merged = {"values": np.concatenate([r["values"] for r in ordered])} if ordered else {
        "values": np.zeros((0, len(columns)))}
    if keep_timeseries and ordered:
        merged["series"] = np.concatenate([r["series"] for r in ordered])
    return merged


def sweep(scenario: Scenario | str, grid: dict[str, list[Any] | str],
          tdpc: list[str] | None = None, executor: LocalExecutor | DaskExecutor | None = None,
          out: str | Path | None = None, keep_timeseries: bool = False,
          progress: Progress | None = None, overrides: Overrides = None,
          command: list[str] | None = None) -> xr.Dataset:
    """Sweep `scenario` over the Cartesian product of `grid` and the presets `tdpc`.

    `grid` maps a scenario key to a list of values or a spec string (`"100:10000:20log"`);
    `tdpc` defaults to the scenario's own preset. Returns an xarray Dataset with one dimension
    per grid key and `tdpc` (labelled by `TdpcOptions.label`); with `out`, also writes
    `sweep.nc` and `sweep.csv` there and resumes a sweep that was interrupted. `overrides`
    (as for `load_scenario`) are applied to `scenario` and, with `command` (the command line;
    None from Python), recorded in the outputs (`telepass.provenance`).
    """
    base = load_scenario(scenario, overrides)
    axes = {k: parse_spec(k, v) if isinstance(v, str) else list(v) for k, v in grid.items()}
    presets = list(tdpc) if tdpc else [base.tdpc.preset]
    check_axes(base, axes, presets)
    if keep_timeseries and ({"duration", "sample_rate"} & set(axes)):
        raise ScenarioError("--keep-timeseries", None, "needs one duration and sample_rate "
                            "for every run (they are swept)")
    points = grid_points(axes, presets)
    check_points(base, points)
    options = preset_options(base, presets)
    labels = {preset: o["label"] for preset, o in options.items()}
    described = {**header(base, overrides, command),
                 "tdpc_options": {o["label"]: o for o in options.values()}}
    manifest = {**described, "grid": axes, "tdpc": presets, "keep_timeseries": keep_timeseries}
    target = OutputDir(out, "sweep") if out is not None else None
    merged = run_points(base, points, executor, target, manifest, keep_timeseries, progress)
    ds = to_dataset(base, axes, list(labels.values()), merged, netcdf_attrs(described))
    if target is not None:
        write_outputs(target, ds, list(axes), points, merged["values"], base, labels)
        target.finish()
    return ds


def to_dataset(base: Scenario, axes: dict[str, list[Any]], labels: list[str],
               merged: dict[str, np.ndarray], provenance: dict[str, Any]) -> xr.Dataset:
    """The Dataset; `labels` name the runs along `tdpc`, `provenance` goes into its attrs."""
    import xarray as xr

    dims = [*axes, "tdpc"]
    shape = [len(v) for v in axes.values()] + [len(labels)]
    coords: dict[str, Any] = {k: np.asarray(v) for k, v in axes.items()}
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
                  values: np.ndarray, base: Scenario, labels: dict[str, str]) -> None:
    """`sweep.nc` (the Dataset, NetCDF-4) and `sweep.csv` (one row per point, the run's
    label in the `tdpc` column), atomically."""
    out.write("sweep.nc", lambda p: ds.to_netcdf(p, engine="netcdf4"))
    kinds = metric_columns(base)
    header = [*keys, "tdpc", *kinds]

    def write_csv(path: Path) -> None:
        with path.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            for (overrides, preset), row in zip(points, values, strict=True):
                cells = [_cell(v) for v in overrides.values()] + [labels[preset]]
                cells += [_cell(_typed(v, kind)) for v, kind in zip(row, kinds.values(),
                                                                    strict=True)]
                writer.writerow(cells)

    out.write("sweep.csv", write_csv)


def encode(value: Any) -> float:
    """A metric as a float of the values table: verdicts by index, None as NaN."""
    if value is None:
        return math.nan
    return float(VERDICTS.index(value)) if isinstance(value, str) else float(value)


def _typed(value: float, kind: type) -> Any:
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
