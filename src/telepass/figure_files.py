"""Render several figure files at once: in forked worker processes where the platform forks
(Linux) and there is more than one core, one after the other elsewhere.

Drawing a figure is mostly Python (layout, ticks, text), so threads would not overlap it;
forked processes start with everything this process has imported and computed, so each job
is only its drawing. A job writes its file to a private temporary path (its suffix names the
format) and the bytes come back: the caller writes them where they belong (atomically, into
its output directory). The bytes are the same whichever process drew them.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Mapping
from pathlib import Path

Job = Callable[[Path], object]  # writes one figure file at the path it is given
_JOBS: list[tuple[str, Job]] = []  # what forked workers render, by index


def render(jobs: Mapping[str, Job], meanwhile: Callable[[], object] | None = None,
           workers: int | None = None) -> dict[str, bytes]:
    """The bytes of each file `name` that `jobs[name](path)` writes, in the order of `jobs`;
    `meanwhile()` runs in this process while the workers draw (first, when drawing here).

    Workers are forked only on Linux, with more than one core and job, and while this process
    runs a single thread (forking a threaded process can inherit a lock some thread holds).
    """
    items = list(jobs.items())
    workers = min(len(items), workers or os.cpu_count() or 1)
    if (workers < 2 or not sys.platform.startswith("linux")
            or threading.active_count() > 1):
        if meanwhile is not None:
            meanwhile()
        return {name: _render_one(name, job) for name, job in items}
    _preload()  # once here, not once per worker
    global _JOBS
    _JOBS = items
    try:
        context = multiprocessing.get_context("fork")
        with context.Pool(workers, initializer=_ignore_interrupt) as pool:
            pending = pool.map_async(_render_index, range(len(items)), chunksize=1)
            if meanwhile is not None:
                meanwhile()
            data = pending.get()
    finally:
        _JOBS = []
    return dict(zip((name for name, _ in items), data, strict=True))


def _render_one(name: str, job: Job) -> bytes:
    with tempfile.TemporaryDirectory(prefix="telepass-figure-") as tmp:
        path = Path(tmp) / name
        job(path)
        return path.read_bytes()


def _render_index(index: int) -> bytes:
    return _render_one(*_JOBS[index])


def _ignore_interrupt() -> None:
    """Workers leave Ctrl-C to the parent, which reports it once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _preload() -> None:
    """matplotlib's modules, font list and mathtext parser, before the workers fork."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
    from matplotlib.mathtext import MathTextParser

    MathTextParser("path").parse("$q_m\\omega^{x}$")
