"""Runs/s and peak memory of a 10,000-run sweep of the paper scenario (15 s simulated each).

Run: .venv/bin/python benchmarks/bench_sweep.py [--runs-per-axis N] [--repeat R] [--scheduler S]
The grid is N wall stiffnesses x N/4... : 100 stiffnesses of segment 1 x 25 slave dampings x the
4 main presets = 10,000 runs by default. Prints the median over `--repeat` sweeps after a
small warm-up sweep (which loads the compiled kernel), and the process's peak RSS (for Dask,
the workers' peak too).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time

import telepass
from telepass.executors import make_executor

PRESETS = ["none", "standard", "extended-full", "extended"]


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--stiffnesses", type=int, default=100)
    parser.add_argument("--dampings", type=int, default=25)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--scheduler", default=None)
    args = parser.parse_args()
    grid = {"environment.segments.1.stiffness": f"500:20000:{args.stiffnesses}log",
            "controller.kv": f"40:120:{args.dampings}"}
    n = args.stiffnesses * args.dampings * len(PRESETS)
    sc = telepass.load_scenario("paper")
    telepass.sweep(sc, {"controller.kv": [80.0, 81.0]}, tdpc=PRESETS)  # warm-up
    times = []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as out:
            executor = make_executor(args.workers, args.scheduler)
            t0 = time.perf_counter()
            ds = telepass.sweep(sc, grid, tdpc=PRESETS, executor=executor, out=out)
            times.append(time.perf_counter() - t0)
    wall = statistics.median(times)
    print(f"{n} runs of {sc.duration:g} s ({executor!r}), median of {args.repeat}: "
          f"{wall:.1f} s wall, {n / wall:.0f} runs/s; diverged: {int(ds['diverged'].sum())}")
    print(f"peak memory (this process): {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
