"""Where sweep chunks run: local threads (the default) or a Dask distributed cluster.

A chunk is a pure function call (`telepass.studies.sweep.run.run_chunk`), so the executor only
decides
where it runs, never what it computes: results are identical bit for bit on every executor.
The compiled batch releases the GIL, so local threads use all cores without copying data
between processes. An executor entered again while entered (a sweep given one the caller has
already entered) keeps its pool or connection: the caller can connect first, and a scheduler
that cannot be reached then fails before anything is written.
"""

from __future__ import annotations

import itertools
import logging
import os
import re
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

from telepass.errors import ScenarioError

IN_FLIGHT = 2  # chunks per worker submitted at a time (running, queued or not yet taken)
CONNECT_TIMEOUT = "10s"  # to a remote scheduler
MAX_LOCAL_WORKERS = 4 * (os.cpu_count() or 1)  # local:N processes (each loads telepass)
_TCP = re.compile(r"tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+)(?::(?P<port>[0-9]{1,5}))?")


class LocalExecutor:
    """Chunks on `workers` threads of this process (default: one per core)."""

    def __init__(self, workers: int | None = None):
        if workers is not None and workers < 1:
            raise ScenarioError("--workers", None, f"must be >= 1 (got {workers})")
        self.workers = workers or os.cpu_count() or 1
        self._pool: ThreadPoolExecutor | None = None
        self._depth = 0

    def __enter__(self) -> LocalExecutor:
        if self._depth == 0:
            self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="telepass-sweep")
        self._depth += 1
        return self

    def __exit__(self, *exc: object) -> None:
        self._depth -= 1
        if self._depth == 0 and self._pool is not None:
            # On Ctrl-C: drop queued chunks; a running chunk ends on its own (it is short).
            self._pool.shutdown(wait=exc[0] is None, cancel_futures=True)
            self._pool = None

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """`fn(task)` of every task, as they finish. At most IN_FLIGHT tasks per worker are
        queued, running or finished but not yet taken, and a taken result is not kept: what a
        sweep holds in flight does not grow with its size."""
        assert self._pool is not None, "use the executor as a context manager"
        pending = iter(tasks)
        running: set[Future] = set()
        while True:
            for task in itertools.islice(pending, IN_FLIGHT * self.workers - len(running)):
                running.add(self._pool.submit(fn, task))
            if not running:
                return
            done, running = wait(running, return_when=FIRST_COMPLETED)
            while done:
                yield done.pop().result()

    def __repr__(self) -> str:
        return f"local ({self.workers} threads)"


class DaskExecutor:
    """Chunks on a Dask distributed cluster: `tcp://host:port`, or `local:N` to start one here.

    Workers of a remote cluster need the same telepass installed.
    """

    def __init__(self, address: str):
        self.address = address
        self._client: Any = None
        self._cluster: Any = None
        self._depth = 0
        self._log_level: int | None = None
        if address.startswith("local:"):
            count = address.removeprefix("local:")
            if not (count.isascii() and count.isdigit()
                    and 1 <= int(count) <= MAX_LOCAL_WORKERS):
                raise ScenarioError("--scheduler", None, f"local:N needs a worker count from 1 "
                                    f"to {MAX_LOCAL_WORKERS} (got {address!r})")
            self.workers = int(count)
        elif _is_tcp_address(address):
            self.workers = 0  # known once connected
        else:
            raise ScenarioError("--scheduler", None, f"expected tcp://host:port or local:N "
                                f"(got {address!r})")

    def __enter__(self) -> DaskExecutor:
        if self._depth == 0:
            self._connect()
        self._depth += 1
        return self

    def _connect(self) -> None:
        from distributed import Client, LocalCluster

        try:
            if self.address.startswith("local:"):
                with _workers_ignore_interrupts():
                    # silence_logs: the workers' own log (a chunk cancelled by Ctrl-C, a
                    # heartbeat cut short by the closing scheduler) stays off the terminal; a
                    # chunk that fails still raises its error here, through its future
                    self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                                 # ":0", a free port: None does not turn
                                                 # the dashboard off (dask/distributed#8136)
                                                 # and warns when 8787 is taken
                                                 processes=True, dashboard_address=":0",
                                                 host="127.0.0.1",
                                                 silence_logs=logging.CRITICAL)
                self._client = Client(self._cluster)
            else:
                self._client = Client(self.address, timeout=CONNECT_TIMEOUT)
                self.workers = sum(self._client.nthreads().values())
        except (OSError, TimeoutError) as exc:
            self._close()
            raise ScenarioError("--scheduler", None,
                                f"cannot reach {self.address}: {exc}") from None
        except BaseException:
            self._close()
            raise

    def __exit__(self, *exc: object) -> None:
        self._depth -= 1
        if self._depth == 0:
            self._close()

    def _close(self) -> None:
        try:
            if self._client is not None:
                self._client.close()
            if self._cluster is not None:
                self._cluster.close()
        finally:
            self._client = self._cluster = None
            if self._log_level is not None:  # as before a Ctrl-C
                logging.getLogger("distributed").setLevel(self._log_level)
                self._log_level = None

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        from distributed import as_completed as dask_as_completed

        pending = iter(tasks)
        window = IN_FLIGHT * max(self.workers, 1)
        futures = {self._client.submit(fn, task, pure=False)
                   for task in itertools.islice(pending, window)}
        finished = dask_as_completed(futures)
        try:
            for future in finished:  # as in LocalExecutor: IN_FLIGHT tasks per worker
                futures.discard(future)
                for task in itertools.islice(pending, 1):
                    new = self._client.submit(fn, task, pure=False)
                    futures.add(new)
                    finished.add(new)
                yield future.result()
        except KeyboardInterrupt:
            # what the cancel and close below cut short (a result being gathered) is no
            # news after Ctrl-C: distributed stays quiet until the cluster is closed
            log = logging.getLogger("distributed")
            self._log_level = log.level
            log.setLevel(logging.CRITICAL)
            raise
        finally:
            self._client.cancel(list(futures))

    def __repr__(self) -> str:
        return f"dask {self.address} ({self.workers} workers)"


def _is_tcp_address(address: str) -> bool:
    """`tcp://host` or `tcp://host:port` with a port from 1 to 65535."""
    match = _TCP.fullmatch(address)
    return match is not None and (match["port"] is None or 1 <= int(match["port"]) <= 65535)


@contextmanager
def _workers_ignore_interrupts():
    """Processes started inside inherit an ignored SIGINT: Ctrl-C (sent to the whole process
    group) reaches this process alone, which stops the sweep and reports it in one line,
    instead of every worker printing a traceback. (A Ctrl-C while they start is dropped.)"""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def make_executor(workers: int | None = None,
                  scheduler: str | None = None) -> LocalExecutor | DaskExecutor:
    """The executor the CLI options ask for."""
    if scheduler is not None:
        if workers is not None:
            raise ScenarioError("--workers", None, "give --workers or --scheduler, not both "
                                "(use --scheduler local:N for N Dask workers)")
        return DaskExecutor(scheduler)
    return LocalExecutor(workers)
