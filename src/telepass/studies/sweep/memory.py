"""The memory a sweep needs, estimated before any run, against the limit it must stay under.

Three parts (bytes):

- metrics, held for every point: `POINT_BYTES + COLUMN_BYTES x columns` (the point's
  overrides and Python objects, the values table, the Dataset's typed copy of it; measured
  with tracemalloc, `benchmarks/bench_sweep_memory.py`: 155 bytes + 11.2 bytes a column, on
  one grid axis as on three, so the estimate is about twice what is measured);
- in flight: on each local worker (one for Dask, whose workers hold their own) a running
  chunk's inputs (the set-point table, `2 x (2 substeps samples + 1) x 8`, twice, once per
  run when the grid changes it, else once; the force noise, `2 x samples x 8` a run) and one
  run's kernel buffers (`(signals + 11 / 2) x samples x 8`); when time series are kept, the
  series of the chunks submitted but not yet stored (`IN_FLIGHT` per worker, and the one being
  stored: `runs x signals x samples x 8` each);
- time series held in memory: `points x signals x samples x 8`, only when they cannot be
  streamed to disk (`telepass.sweep` without `out`).

The limit is half the memory of this machine (or of its cgroup, if lower); 8 GiB where that
cannot be read.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from telepass.errors import ScenarioError
from telepass.metrics.contact import PRESS_FIELDS
from telepass.sim.signals import SIGNALS
from telepass.studies.sweep.executors import IN_FLIGHT

POINT_BYTES = 768
COLUMN_BYTES = 16
FALLBACK_LIMIT = 8 * 2**30
CGROUP_FILES = (Path("/sys/fs/cgroup/memory.max"),
                Path("/sys/fs/cgroup/memory/memory.limit_in_bytes"))


@dataclass(frozen=True)
class Need:
    points: int
    metrics: int
    in_flight: int
    series: int  # held in memory (0 when streamed or not kept)

    @property
    def total(self) -> int:
        return self.metrics + self.in_flight + self.series


def memory_limit() -> int:
    """Half of this machine's memory, or of its cgroup's limit if that is lower."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return FALLBACK_LIMIT
    for path in CGROUP_FILES:
        try:
            text = path.read_text().strip()
        except OSError:
            continue
        if text.isdigit():
            total = min(total, int(text))
    return total // 2 if total > 0 else FALLBACK_LIMIT


def estimate(points: int, columns: int, samples: int, substeps: int, workers: int,
             chunk: int, tables_per_chunk: int, keep_timeseries: bool,
             series_in_memory: bool) -> Need:
    """The memory of a sweep of `points` runs of `samples` samples each (see the module)."""
    table = 2 * (2 * substeps * max(samples - 1, 0) + 1) * 8
    buffers = (len(SIGNALS) + len(PRESS_FIELDS) / 2) * samples * 8
    running = workers * (2 * table * tables_per_chunk + chunk * 2 * samples * 8 + buffers)
    kept = (IN_FLIGHT * workers + 1) * chunk * len(SIGNALS) * samples * 8
    in_flight = running + (kept if keep_timeseries else 0)
    series = points * len(SIGNALS) * samples * 8 if series_in_memory else 0
    return Need(points, points * (POINT_BYTES + COLUMN_BYTES * columns), int(in_flight), series)


def size(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError


def check(need: Need, limit: int | None = None, can_stream: bool = False) -> None:
    """Refuse (ScenarioError, one line) a sweep that would need more than `limit`."""
    limit = memory_limit() if limit is None else limit
    if need.total <= limit:
        return
    parts = [f"{size(need.metrics)} of metrics", f"{size(need.in_flight)} in flight"]
    if need.series:
        parts.insert(0, f"{size(need.series)} of time series")
    hint = ("pass out=DIR to stream the time series to disk" if need.series and can_stream
            else "sweep fewer points or shorter runs")
    raise ScenarioError("--grid", None, f"the sweep of {need.points} runs would need "
                        f"{size(need.total)} of memory ({', '.join(parts)}), above the limit "
                        f"of {size(limit)} (half this machine's memory); {hint}")
