"""Median compute time of one `telepass design --json` answer (every criterion, with their
bisections) on the paper scenario, per model, after a warm-up; and with a 10 ms channel delay
each way (the delayed two-port, its packet registers and denser frequency grids).
Run: .venv/bin/python benchmarks/bench_design.py
"""

from __future__ import annotations

import argparse
import statistics
import time

import telepass
from telepass.analysis.design import design_report
from telepass.analysis.sampled_poles import _zoh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()
    cases = [("paper", telepass.load_scenario("paper")),
             ("paper, 10 ms delay", telepass.load_scenario("paper", {"channel.delay": 0.01}))]
    for (label, sc), model in [(c, m) for c in cases for m in ("continuous", "sampled")]:
        design_report(sc, model=model)  # warm-up
        times = []
        for _ in range(args.repeat):
            _zoh.cache_clear()  # each answer pays its own discretisations, as a new process
            t0 = time.perf_counter()
            design_report(sc, model=model)
            times.append(time.perf_counter() - t0)
        print(f"telepass design ({label}, K_e_max = 2000 N/m, {model}): median "
              f"{statistics.median(times):.3f} s of {args.repeat} (min {min(times):.3f} s, "
              f"max {max(times):.3f} s)")

if __name__ == "__main__":
    main()
