"""Runs/s and peak memory of a 10,000-run sweep of the paper scenario (15 s simulated each),
and the wall time of the default complementarity map.

Run: .venv/bin/python benchmarks/bench_sweep.py [--repeat R] [--workers N | --scheduler S]
The grid is 100 stiffnesses of segment 1 (500 ... 20000 N/m) x 25 controller dampings x the 4
main presets = 10,000 runs. Prints medians over `--repeat` after a small warm-up sweep (which
loads the compiled kernel) and this process's peak RSS (with Dask, workers are separate
processes: their memory is not included). Local threads also report the CPU time the sweep
took: on a shared, loaded machine, CPU seconds / cores is what the wall time would be with the
cores to itself (the target: <= 15 s on 2 cores).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time

import telepass
from telepass.studies.complementarity import complementarity
from telepass.studies.sweep.executors import make_executor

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
    times, cpu = [], []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as out:
            executor = make_executor(args.workers, args.scheduler)
            t0, c0 = time.perf_counter(), time.process_time()
            ds = telepass.sweep(sc, grid, tdpc=PRESETS, executor=executor, out=out)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    wall = statistics.median(times)
    print(f"{n} runs of {sc.duration:g} s ({executor!r}), median of {args.repeat}: "
          f"{wall:.1f} s wall, {n / wall:.0f} runs/s; diverged: {int(ds['diverged'].sum())}")
    if args.scheduler is None:
        workers = executor.workers
        print(f"  CPU time in this process: {statistics.median(cpu):.1f} s "
              f"({statistics.median(cpu) / workers:.1f} s on {workers} idle cores)")
    print(f"peak memory (this process): {peak_rss_mib():.0f} MiB")
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        report = complementarity(sc, executor=make_executor(args.workers, args.scheduler))
        times.append(time.perf_counter() - t0)
    runs = len(report["per_ke"]) * 3 + len(report["map"]["ke"]) * len(report["map"]["mu_lambda"])
    print(f"default complementarity map ({runs} runs + FD bounds), median of {args.repeat}: "
          f"{statistics.median(times):.1f} s wall")


if __name__ == "__main__":
    main()
