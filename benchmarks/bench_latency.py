"""Latency a user feels: wall time of three commands, each in a fresh subprocess.

    telepass --help                  target <= 0.5 s
    telepass design --out DIR        target <= 2 s
    telepass run --out DIR           target <= 3 s (a second run: compiled code cached on disk)

Each command runs once as a warm-up (it fills numba's on-disk cache and the OS file cache),
then `--repeat` times; the median (and min, max) wall time is printed, with the median CPU time
of the command and the processes it waited for (user + system: what the wall time would be on
one core) and the load average, since on a busy machine wall times grow with the load.
Run: .venv/bin/python benchmarks/bench_latency.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"telepass --help": 0.5, "telepass design --out DIR": 2.0,
           "telepass run --out DIR": 3.0}


def telepass_command() -> list[str]:
    """The installed console script next to this interpreter, else `python -m telepass`."""
    script = Path(sys.executable).with_name("telepass")
    return [str(script)] if script.exists() else [sys.executable, "-m", "telepass"]


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def wall_times(cmd: list[str], repeat: int) -> tuple[list[float], list[float]]:
    """Wall and CPU times of `repeat` runs of `cmd`, after a warm-up."""
    subprocess.run(cmd, check=True, capture_output=True)  # warm-up
    times, cpu = [], []
    for _ in range(repeat):
        c0, t0 = _cpu(), time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
        cpu.append(_cpu() - c0)
    return times, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    telepass = telepass_command()
    with tempfile.TemporaryDirectory() as tmp:
        commands = {
            "telepass --help": [*telepass, "--help"],
            "telepass design --out DIR": [*telepass, "design", "--out", f"{tmp}/design"],
            "telepass run --out DIR": [*telepass, "run", "--out", f"{tmp}/run"],
        }
        print(f"median wall time of {args.repeat} runs after a warm-up ({' '.join(telepass)})")
        for name, cmd in commands.items():
            times, cpu = wall_times(cmd, args.repeat)
            median = statistics.median(times)
            verdict = "ok" if median <= TARGETS[name] else "SLOW"
            print(f"  {name:28s} {median:6.2f} s  (min {min(times):.2f}, max {max(times):.2f}; "
                  f"cpu {statistics.median(cpu):.2f} s; target <= {TARGETS[name]:g} s: "
                  f"{verdict})")
    print(f"load average (1, 5, 15 min) after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}"
          f" on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
