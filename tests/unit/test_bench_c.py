"""benchmarks/bench_c.py's C transcription does the same work as `simulate(paper, extended)`:
its end state and every metric of the `summarise` row agree with telepass (the two felt
stiffnesses, which it solves without LAPACK, to 1e-9). The times are the benchmark's, not a
test's. Skips without a C compiler."""

import importlib.util
import shutil
import sys
from pathlib import Path

import pytest

import telepass

BENCH = Path(__file__).parents[2] / "benchmarks"


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                    reason="no C compiler")
@pytest.mark.parametrize("cached", [False, True])
def test_the_c_transcription_computes_what_telepass_does(cached, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))  # bench_c imports bench_simulate from there
    spec = importlib.util.spec_from_file_location("bench_c", BENCH / "bench_c.py")
    bench_c = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "bench_c", bench_c)
    spec.loader.exec_module(bench_c)
    c = bench_c.c_run(1, cached=cached)
    assert bench_c.agreement(telepass.simulate("paper", "extended"), c[1:]) == []
