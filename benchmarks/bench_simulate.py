"""Median wall time of one 15 s paper-scenario run per TDPC preset, after a warm-up.

Run: .venv/bin/python benchmarks/bench_simulate.py [--repeat N]
Also a delayed channel (`[channel] delay = 0.05`, `extended`) against the ideal one, and the
CLI end to end (`telepass run --tdpc extended`, compiled code cached on disk).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import telepass
from telepass.config.presets import resolve
from telepass.metrics.summary import run_summary
from telepass.sim.channel import arrivals
from telepass.sim.loop import run_sites
from telepass.sim.signals import SIGNALS
from telepass.sim.simulate import site_inputs


def median_seconds(fn, repeat: int) -> float:
    fn()  # warm-up: loads or compiles the kernel
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    sc = telepass.load_scenario("paper")
    print(f"paper scenario: {sc.duration:g} s at {sc.sample_rate:g} Hz, "
          f"median of {args.repeat} after a warm-up")
    for preset in ("none", "standard", "extended-full", "extended"):
        options = resolve(sc.tdpc, preset)
        sites = site_inputs(sc, options)
        out = np.zeros((len(SIGNALS), sc.n_samples + 1))
        kernel = median_seconds(lambda sites=sites, out=out: run_sites(*sites, out), args.repeat)
        n_valid = run_sites(*sites, out)
        summary = median_seconds(lambda out=out, n=n_valid: run_summary(sc, out, n), args.repeat)
        whole = median_seconds(lambda preset=preset: telepass.simulate(sc, preset), args.repeat)
        print(f"  {preset:14s} simulate() {whole * 1e3:6.2f} ms   two-site loop {kernel * 1e3:6.2f}"
              f" ms   metrics and verdicts "
              f"{summary * 1e3:5.2f} ms")
    delayed = telepass.load_scenario(sc, {"channel.delay": 0.05})
    ideal_s = median_seconds(lambda: telepass.simulate(sc, "extended"), args.repeat)
    delayed_s = median_seconds(lambda: telepass.simulate(delayed, "extended"), args.repeat)

    def fresh_channel():
        arrivals.cache_clear()  # as a sweep over delays computes each run's tables
        telepass.simulate(delayed, "extended")

    fresh_s = median_seconds(fresh_channel, args.repeat)
    print(f"  extended, channel delay 50 ms: simulate() {delayed_s * 1e3:6.2f} ms, "
          f"{delayed_s / ideal_s:.2f} x the ideal channel's {ideal_s * 1e3:.2f} ms; with its "
          f"channel tables computed: {fresh_s * 1e3:.2f} ms, {fresh_s / ideal_s:.2f} x")
    with tempfile.TemporaryDirectory() as out_dir:
        cmd = [sys.executable, "-m", "telepass", "run", "--tdpc", "extended", "--out", out_dir]
        wall = median_seconds(lambda: subprocess.run(cmd, check=True, capture_output=True), 5)
    print(f"  CLI `telepass run --tdpc extended` (cached compile): {wall:.2f} s wall, median of 5")


if __name__ == "__main__":
    main()
