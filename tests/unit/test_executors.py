"""Executors: addresses checked before anything starts, connected once however often entered,
and a failed or refused sweep leaves no output directory and no process behind."""

import os
import subprocess
import sys
import uuid

import psutil
import pytest

import telepass
from telepass.studies.sweep.executors import MAX_LOCAL_WORKERS, DaskExecutor, LocalExecutor


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tcp://scheduler", "tcp://[::1]:1",
                                     "tcp://a-b.example.org:65535", "local:1"])
def test_good_addresses_are_accepted(address):
    assert DaskExecutor(address).address == address


@pytest.mark.parametrize("address", [
    "udp://x", "tls://x:1", "tcp://", "tcp://h:0", "tcp://h:65536", "tcp://h:80/path",
    "tcp://h:\u00b2", "x", "", "local:0", "local:-1", "local:\u00b2", "local:",
    f"local:{MAX_LOCAL_WORKERS + 1}",
])
def test_bad_addresses_are_one_error_before_anything_starts(address):
    with pytest.raises(telepass.ScenarioError, match="^--scheduler: "):
        DaskExecutor(address)


def test_a_local_executor_entered_twice_keeps_one_pool():
    executor = LocalExecutor(2)
    with executor:
        pool = executor._pool
        with executor:
            assert executor._pool is pool
        assert executor._pool is pool  # the inner exit leaves it to the outer one
        assert list(executor.map_unordered(abs, [-1, -2])) in ([1, 2], [2, 1])
    assert executor._pool is None


class _Client:
    closed = 0

    def close(self):
        _Client.closed += 1


def test_a_dask_executor_entered_twice_connects_once(monkeypatch):
    connects = []

    def connect(self):
        connects.append(self.address)
        self._client = _Client()

    monkeypatch.setattr(DaskExecutor, "_connect", connect)
    executor = DaskExecutor("tcp://127.0.0.1:8786")
    with executor:
        with executor:
            pass
        assert _Client.closed == 0 and executor._client is not None
    assert connects == ["tcp://127.0.0.1:8786"]
    assert _Client.closed == 1 and executor._client is None


def _run_marked(args: list[str], env: dict[str, str] | None = None):
    """Run the CLI in a process whose environment carries a mark; the processes still marked
    after it ended (its children inherit the mark) are what it left behind."""
    mark = f"telepass-test-{uuid.uuid4()}"
    proc = subprocess.run([sys.executable, "-m", "telepass", *args], capture_output=True,
                          text=True, env={**os.environ, **(env or {}), "TELEPASS_MARK": mark})
    left = []
    for p in psutil.process_iter():
        try:
            if p.environ().get("TELEPASS_MARK") == mark:
                left.append(p.cmdline())
        except (psutil.AccessDenied, psutil.NoSuchProcess, psutil.ZombieProcess):
            pass
    return proc, left


def test_an_unreachable_scheduler_leaves_no_directory_and_no_process(tmp_path):
    out = tmp_path / "out"
    proc, left = _run_marked(["sweep", "paper", "--grid", "controller.kv=60,80",
                              "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)])
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("telepass: error: --scheduler: cannot reach tcp://127.0.0.1:1: ")
    assert not out.exists()
    assert left == []


def test_a_refused_sweep_on_a_local_cluster_stops_its_workers(tmp_path):
    out = tmp_path / "out"
    proc, left = _run_marked(["sweep", "paper", "--grid", "controller.kv=-1,80",
                              "--scheduler", "local:1", "--out", str(out)])
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        "telepass: error: --grid: controller.kv: Input should be greater than or equal to 0 "
        "(got -1)"]
    assert not out.exists()
    assert left == []
