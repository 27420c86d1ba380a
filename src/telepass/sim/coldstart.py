"""The first run of fresh sources compiles the simulation kernel for a while: say so, in one
line on stderr, when that is a terminal (a program reading stderr gets nothing new).

"First" is known from a marker in the keyed cache directory (`telepass.sim.cachekey`),
written once a run has compiled and cached everything it uses; without a cache every run
compiles.
"""

from __future__ import annotations

import sys
from typing import TextIO

from telepass.sim.jit import CACHE_DIR, CACHED

MARKER = CACHE_DIR / "simulate.compiled"
# CPU seconds of the first `telepass run paper --tdpc extended` beyond a warm one
# (benchmarks/bench_cold_start.py)
SECONDS = 20


def compiled() -> bool:
    """Whether the run's compiled code is in the cache already."""
    return CACHED and MARKER.exists()


def notice(stream: TextIO, compiled: bool) -> str | None:
    """The line to print on `stream` before a run, or None: only a first compile, and only
    on a terminal."""
    if compiled or not stream.isatty():
        return None
    return f"telepass: compiling the simulation kernel (first run, about {SECONDS} s)..."


def announce(compiled: bool) -> None:
    line = notice(sys.stderr, compiled)
    if line is not None:
        print(line, file=sys.stderr, flush=True)


def mark() -> None:
    """Record that a run compiled and cached its code (nothing where there is no cache)."""
    if CACHED:
        try:
            MARKER.touch()
        except OSError:  # the directory was removed meanwhile: the next run says so again
            pass
