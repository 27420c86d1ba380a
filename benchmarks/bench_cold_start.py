"""The first `telepass run` after a fresh install: its time with an empty compiled-code cache
(everything compiled) beside the time with the cache it left (everything loaded).

Each repeat runs, in a fresh process with `TELEPASS_CACHE_DIR` pointing at a new empty
directory, `telepass run paper --tdpc extended` (cold), then the same command again (warm);
with `--main-job` also `make run`'s job, `telepass run` (the paper scenario, four presets),
cold then warm. Prints the medians of wall and CPU seconds (the process's user + system time,
which a loaded machine stretches less than the wall time) and the load average, since a cold
start is one long compile: on a busy machine its wall time is mostly waiting.

Run: .venv/bin/python benchmarks/bench_cold_start.py [--repeat N] [--main-job]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TELEPASS = str(Path(sys.executable).with_name("telepass"))
COMMANDS = {"run paper --tdpc extended": ["run", "paper", "--tdpc", "extended"],
            "run (make run's job)": ["run"]}


def timed(args: list[str], cache: Path, out: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of one `telepass` process."""
    # numba's variable too: so that a telepass older than its keyed cache is measured alike
    env = {**os.environ, "TELEPASS_CACHE_DIR": str(cache), "NUMBA_CACHE_DIR": str(cache)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([TELEPASS, *args, "--out", str(out)], env=env, check=True,
                   stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--main-job", action="store_true",
                        help="also time `telepass run` with its four presets")
    args = parser.parse_args()
    names = list(COMMANDS) if args.main_job else list(COMMANDS)[:1]
    times: dict[tuple[str, str], list[tuple[float, float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([TELEPASS, "--help"], check=True, stdout=subprocess.DEVNULL)  # file cache
        for i in range(args.repeat):
            for name in names:
                cache = Path(tmp) / f"cache-{i}-{names.index(name)}"
                for state in ("cold", "warm"):
                    times.setdefault((name, state), []).append(
                        timed(COMMANDS[name], cache, Path(tmp) / "out"))
                shutil.rmtree(cache)
    print(f"telepass cold start: medians of {args.repeat} repeats (wall s / CPU s), "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for name in names:
        cells = []
        for state in ("cold", "warm"):
            runs = times[name, state]
            cells.append(f"{state} {statistics.median(w for w, _ in runs):6.2f} / "
                         f"{statistics.median(c for _, c in runs):6.2f}")
        print(f"  {name:28s} " + "   ".join(cells))


if __name__ == "__main__":
    main()
