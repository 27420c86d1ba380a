"""Ctrl-C during a sweep on a local Dask cluster: one line, exit code 130, no worker noise.

A terminal's Ctrl-C reaches the whole foreground process group, so the test starts the sweep
in a session of its own and sends SIGINT to that group once a chunk is stored.
"""

import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="process groups and SIGINT as on Linux")


def test_ctrl_c_on_a_dask_sweep_prints_one_line(tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "telepass", "sweep", "paper", "--grid",
           "controller.kv=10:200:8000", "--scheduler", "local:2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not any((out / "chunks").glob("*.npz")):  # the workers are running chunks
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no chunk finished within 120 s"
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, stderr
    assert stdout == ""
    for noise in ("Traceback", "WARNING", "ERROR"):
        assert noise not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines[-1].startswith("telepass: error: interrupted; finished chunks are kept in")
    # besides that line only the progress bar, which stopped short of the end
    assert all(line.startswith("sweep paper") for line in lines[:-1]), stderr
    assert "8000/8000" not in stderr
