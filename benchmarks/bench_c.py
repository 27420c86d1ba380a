"""telepass against a plain C transcription of the same work, in one run.

benchmarks/c/paper_kernel.c transcribes what `simulate(paper, "extended")` computes on the
ideal channel: the set-point table, the RK4 plant, the P-F controller, balance and damper, and
the run metrics (`telepass.metrics.summary.summarise`: per-segment and per-phase sums, the press
table
with its rebounds and verdicts, the felt-stiffness fits). This script compiles it (`cc -O2`),
checks that it reproduces telepass's numbers (the end state and every metric of the row bit
for bit, the two felt stiffnesses, which C solves without LAPACK, to 1e-9), and prints the
medians of rounds that time each contender in turn, after a warm-up. Both sides are timed
with the set-point table computed in each run and with it kept between runs (as telepass
keeps it). Skips cleanly without a C compiler.

Run: .venv/bin/python benchmarks/bench_c.py [--repeat N]
"""

from __future__ import annotations

import argparse
import math
import shutil
import statistics
import subprocess
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

import telepass
from telepass.config.presets import resolve
from telepass.metrics.summary import RUN_FIELDS, SEGMENT_FIELDS, row_length, run_summary
from telepass.sim.loop import run_sites
from telepass.sim.setpoints import clear_caches
from telepass.sim.signals import SIGNALS
from telepass.sim.simulate import site_inputs

SOURCE = Path(__file__).parent / "c" / "paper_kernel.c"


@contextmanager
def c_program():
    """The compiled C program (a path), or None without a C compiler."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        yield None
        return
    with tempfile.TemporaryDirectory() as tmp:
        binary = Path(tmp) / "paper_kernel"
        subprocess.run([cc, "-O2", "-o", str(binary), str(SOURCE), "-lm"], check=True)
        yield binary


def c_output(binary: Path, repeat: int, cached: bool = False) -> list[float]:
    """(median seconds, q_m end, q_s end, H end, *metrics row) of `repeat` timed runs of the
    C program after its warm-up; `cached`: its set-point table computed once, before them."""
    command = [str(binary), str(repeat), *(["cached"] if cached else [])]
    line = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return [float(v) for v in line.split()]


def c_run(repeat: int, cached: bool = False) -> list[float] | None:
    """`c_output` of a freshly compiled program, or None without a C compiler."""
    with c_program() as binary:
        return None if binary is None else c_output(binary, repeat, cached)


def agreement(result: telepass.Result, c: list[float]) -> list[str]:
    """The numbers where C and telepass disagree (empty: they agree)."""
    sc = result.scenario
    out = np.vstack([getattr(result, name) for name in SIGNALS])
    row, _ = run_summary(sc, out, out.shape[1])
    names = ["q_m end", "q_s end", "H end", *RUN_FIELDS,
             *(f"segments.{i}.{f}" for i in range(len(sc.environment.segments))
               for f in SEGMENT_FIELDS)]
    ours = [result.q_m[-1], result.q_s[-1], result.H[-1], *row.tolist()]
    wrong = []
    for name, a, b in zip(names, ours, c, strict=True):
        if name.endswith("felt_stiffness"):  # LAPACK in telepass, plain elimination in C
            same = math.isclose(a, b, rel_tol=1e-9) or (math.isnan(a) and math.isnan(b))
        else:
            same = a == b or (math.isnan(a) and math.isnan(b))
        if not same:
            wrong.append(f"{name}: {a!r} != {b!r}")
    return wrong


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    with c_program() as binary:
        if binary is None:
            print("no C compiler (cc/gcc) found: skipped")
            return
        compare(binary, args.repeat)


def compare(binary: Path, repeat: int) -> None:
    """Agreement, then the medians of `repeat` rounds, each timing every contender once in
    turn, after one untimed run of its own (the C program is a process per round: its warm-up,
    then one timed run), so that a shared, noisy machine slows them alike and the ratios
    hold."""
    sc = telepass.load_scenario("paper")
    print(f"paper scenario, preset extended, ideal channel, median of {repeat} rounds after "
          "a warm-up")
    n_metrics = row_length(len(sc.environment.segments))
    for cached in (False, True):
        wrong = agreement(telepass.simulate(sc, "extended"), c_output(binary, 1, cached)[1:])
        table = "kept between runs" if cached else "computed in each run"
        print(f"  C (set-point table {table}) and telepass agree on the end state and all "
              f"{n_metrics} metrics of the row: "
              f"{'yes' if not wrong else 'NO: ' + '; '.join(wrong)}")
    inputs = site_inputs(sc, resolve(sc.tdpc, "extended"))
    out = np.zeros((len(SIGNALS), sc.n_samples + 1))

    def cold():
        clear_caches()
        telepass.simulate(sc, "extended")

    def timed(fn) -> float:  # as the C program: one run to warm the caches, one timed
        fn()
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0

    contenders = {
        "c": lambda: c_output(binary, 1)[0],
        "c cached": lambda: c_output(binary, 1, cached=True)[0],
        "simulate cold": lambda: timed(cold),
        "simulate": lambda: timed(lambda: telepass.simulate(sc, "extended")),
        "loop": lambda: timed(lambda: run_sites(*inputs, out)),
    }
    for fn in contenders.values():  # warm-up: loads or compiles the kernel
        fn()
    times: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(repeat):
        for name, fn in contenders.items():
            times[name].append(fn())
    m = {name: statistics.median(values) for name, values in times.items()}
    low = {name: min(values) for name, values in times.items()}

    def line(label: str, name: str, c: str | None = None) -> None:
        ratio = (f" ({m[name] / m[c]:.2f} x C; fastest runs {low[name] / low[c]:.2f} x)"
                 if c else "")
        print(f"    {label:42s}{m[name] * 1e3:7.2f} ms{ratio}")

    print("  with the set-point table computed in each run:")
    line("C (set-point table, kernel, run metrics)", "c")
    line("telepass simulate()", "simulate cold", "c")
    print("  with the set-point table kept between runs:")
    line("C (kernel, run metrics)", "c cached")
    line("telepass simulate()", "simulate", "c cached")
    line("telepass run_sites (the loop) alone", "loop", "c cached")


if __name__ == "__main__":
    main()
