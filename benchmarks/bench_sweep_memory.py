"""Memory a sweep holds per point, measured with tracemalloc, beside
`telepass.studies.sweep.memory`.

Run: .venv/bin/python benchmarks/bench_sweep_memory.py
Sweeps 0.05 s runs (so per-run buffers are negligible) over 1000 and 4000 points with 2 and 6
wall segments; the slope of the peak against the number of points is the memory a point
holds, split into a fixed part and a part per metric column. Then it compares the estimate
with the measured peak of sweeps whose runs are long (in-flight buffers, time series in
memory, time series streamed to disk).
"""

from __future__ import annotations

import gc
import tempfile
import tracemalloc

import numpy as np

import telepass
from telepass.studies.sweep.executors import LocalExecutor
from telepass.studies.sweep.run import memory_need, metric_columns


def peak(scenario, grid, presets, **kwargs) -> int:
    gc.collect()
    tracemalloc.start()
    try:
        telepass.sweep(scenario, grid, presets, executor=LocalExecutor(1), **kwargs)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def with_segments(n: int, duration: float):
    segments = ",".join(f"{{start={i * 0.01},stiffness=500.0}}" for i in range(n))
    return telepass.load_scenario("paper", [f"duration={duration}",
                                            f"environment.segments=[{segments}]"])


def main() -> None:
    with tempfile.TemporaryDirectory() as out:  # warm-up: compiled code, NetCDF modules
        telepass.sweep(with_segments(2, 0.05), {"controller.kv": [80.0, 81.0]}, ["none"],
                       keep_timeseries=True, out=out)
    slopes = {}
    for segments in (2, 6):
        sc = with_segments(segments, 0.05)
        small, large = (peak(sc, {"controller.kv": np.linspace(10, 100, n).tolist()}, ["none"])
                        for n in (1000, 4000))
        slopes[len(metric_columns(sc))] = (large - small) / 3000
        print(f"{segments} segments, {len(metric_columns(sc))} columns: "
              f"{slopes[len(metric_columns(sc))]:.0f} bytes a point")
    (c1, s1), (c2, s2) = slopes.items()
    per_column = (s2 - s1) / (c2 - c1)
    print(f"per point: {s1 - per_column * c1:.0f} bytes + {per_column:.1f} bytes a column")
    sc = telepass.load_scenario("paper", ["duration=15"])
    grid = {"controller.kv": np.linspace(40, 120, 48).tolist()}
    for label, kwargs, in_memory in (("metrics only", {}, False),
                                     ("series in memory", {"keep_timeseries": True}, True)):
        need = memory_need(sc, grid, ["none"], LocalExecutor(1), bool(kwargs), in_memory)
        print(f"{label}: estimate {need.total / 2**20:.1f} MiB, measured "
              f"{peak(sc, grid, ['none'], **kwargs) / 2**20:.1f} MiB")
    with tempfile.TemporaryDirectory() as out:
        need = memory_need(sc, grid, ["none"], LocalExecutor(1), True, False)
        print(f"series streamed: estimate {need.total / 2**20:.1f} MiB, measured "
              f"{peak(sc, grid, ['none'], keep_timeseries=True, out=out) / 2**20:.1f} MiB "
              f"(the series: {need.points * 15 * (sc.n_samples + 1) * 8 / 2**20:.1f} MiB)")


if __name__ == "__main__":
    main()
