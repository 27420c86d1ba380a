"""telepass against a plain C transcription of the same work, in one run.

benchmarks/c/paper_kernel.c transcribes what `simulate(paper, "extended")` computes on the
ideal channel: the set-point table, the RK4 plant, the P-F controller, balance and damper, and
the run metrics (`telepass.metrics.summarise`: per-segment and per-phase sums, the press table
with its rebounds and verdicts, the felt-stiffness fits). This script compiles it (`cc -O2`),
checks that it reproduces telepass's numbers (the end state and every metric of the row bit
for bit, the two felt stiffnesses, which C solves without LAPACK, to 1e-9), and prints the
medians after a warm-up. The C program recomputes its set-point table in every run; telepass
keeps it between runs, so both telepass figures are given. Skips cleanly without a C compiler.

Run: .venv/bin/python benchmarks/bench_c.py [--repeat N]
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import telepass
from telepass.kernel import SIGNALS
from telepass.loop import run_sites
from telepass.metrics import RUN_FIELDS, SEGMENT_FIELDS, run_summary
from telepass.setpoints import clear_caches
from telepass.simulate import site_inputs
from telepass.tdpc import resolve

sys.path.insert(0, str(Path(__file__).parent))
from bench_simulate import median_seconds  # noqa: E402

SOURCE = Path(__file__).parent / "c" / "paper_kernel.c"


def c_run(repeat: int, cached: bool = False) -> list[float] | None:
    """(median seconds, q_m end, q_s end, H end, *metrics row) of the C program, or None;
    `cached`: its set-point table computed once, before the timed runs."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        binary = Path(tmp) / "paper_kernel"
        subprocess.run([cc, "-O2", "-o", str(binary), str(SOURCE), "-lm"], check=True)
        command = [str(binary), str(repeat), *(["cached"] if cached else [])]
        line = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return [float(v) for v in line.split()]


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
    c = c_run(args.repeat)
    if c is None:
        print("no C compiler (cc/gcc) found: skipped")
        return
    c_cached = c_run(args.repeat, cached=True)
    sc = telepass.load_scenario("paper")
    wrong = agreement(telepass.simulate(sc, "extended"), c[1:])
    print(f"paper scenario, preset extended, ideal channel, median of {args.repeat} after a "
          "warm-up")
    print(f"  C and telepass agree on the end state and all {len(c) - 4} metrics of the row: "
          f"{'yes' if not wrong else 'NO: ' + '; '.join(wrong)}")
    inputs = site_inputs(sc, resolve(sc.tdpc, "extended"))
    out = np.zeros((len(SIGNALS), sc.n_samples + 1))
    kernel = median_seconds(lambda: run_sites(*inputs, out), args.repeat)
    cached = median_seconds(lambda: telepass.simulate(sc, "extended"), args.repeat)

    def cold():
        clear_caches()
        telepass.simulate(sc, "extended")

    uncached = median_seconds(cold, args.repeat)
    same = agreement(telepass.simulate(sc, "extended"), c_cached[1:]) == []
    print("  with the set-point table computed in each run:")
    print(f"    C (set-point table, kernel, run metrics)  {c[0] * 1e3:7.2f} ms")
    print(f"    telepass simulate()                       {uncached * 1e3:7.2f} ms "
          f"({uncached / c[0]:.2f} x C)")
    print(f"  with the set-point table kept between runs (C agrees: {'yes' if same else 'NO'}):")
    print(f"    C (kernel, run metrics)                   {c_cached[0] * 1e3:7.2f} ms")
    print(f"    telepass simulate()                       {cached * 1e3:7.2f} ms "
          f"({cached / c_cached[0]:.2f} x C)")
    print(f"    telepass run_sites (the loop) alone       {kernel * 1e3:7.2f} ms "
          f"({kernel / c_cached[0]:.2f} x C)")


if __name__ == "__main__":
    main()
