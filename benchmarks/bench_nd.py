"""Median wall time of the 15 s paper run, 1-DOF against 3-DOF (`--set dof=3`), per preset.

Run: .venv/bin/python benchmarks/bench_nd.py [--repeat N]
The compiled loops alone (`telepass.sim.loop.run_sites`, `telepass.sim.nd.loop.run_sites_nd`)
on inputs built once, after a warm-up (which loads or compiles them), and their ratio; the
issue's target is a 3-DOF run within 2.5x of the 1-DOF one. Also `telepass.simulate` end to
end (inputs, loop, metrics).
"""

from __future__ import annotations

import argparse

import numpy as np
from bench_simulate import median_seconds  # the same warm-up and median (run from benchmarks/)

import telepass
from telepass.config.presets import resolve
from telepass.sim.loop import run_sites
from telepass.sim.nd.build import site_inputs_nd
from telepass.sim.nd.loop import run_sites_nd
from telepass.sim.signals import SIGNALS
from telepass.sim.signals_nd import signal_names
from telepass.sim.simulate import site_inputs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    one = telepass.load_scenario("paper")
    print(f"paper scenario: {one.duration:g} s at {one.sample_rate:g} Hz, median of "
          f"{args.repeat} after a warm-up; loops alone, then simulate() end to end")
    for energy in ("total", "per-axis"):
        three = telepass.load_scenario("paper", {"dof": 3, "tdpc.energy": energy})
        for preset in ("extended", "delayed", "two-layer"):
            inputs_1 = site_inputs(one, resolve(one.tdpc, preset))
            out_1 = np.zeros((len(SIGNALS), one.n_samples + 1))
            options = resolve(three.tdpc, preset)
            inputs_3 = site_inputs_nd(three, options)
            out_3 = np.zeros((len(signal_names(3, energy == "per-axis")), three.n_samples + 1))
            loop_1 = median_seconds(lambda i=inputs_1, o=out_1: run_sites(*i, o), args.repeat)
            loop_3 = median_seconds(lambda i=inputs_3, o=out_3: run_sites_nd(*i, o), args.repeat)
            whole_1 = median_seconds(lambda p=preset: telepass.simulate(one, p), args.repeat)
            whole_3 = median_seconds(lambda p=preset, s=three: telepass.simulate(s, p), args.repeat)
            print(f"  {preset:10s} {energy:9s} loop 1-DOF {loop_1 * 1e3:6.1f} ms  3-DOF "
                  f"{loop_3 * 1e3:6.1f} ms  ratio {loop_3 / loop_1:4.2f}   simulate() "
                  f"{whole_1 * 1e3:6.1f} / {whole_3 * 1e3:6.1f} ms  ratio "
                  f"{whole_3 / whole_1:4.2f}")


if __name__ == "__main__":
    main()
