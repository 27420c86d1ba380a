"""telepass against a plain C transcription of the same work, in one run.

benchmarks/c/paper_kernel.c transcribes the kernel on the paper scenario with the `extended`
preset (set-point table, RK4 plant, P-F controller, balance, damper, per-sample metric sums).
This script compiles it (`cc -O2`), checks that it reproduces telepass's numbers bit for bit,
and prints both medians after a warm-up. Skips cleanly without a C compiler.

Run: .venv/bin/python benchmarks/bench_c.py [--repeat N]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import telepass
from telepass.kernel import SIGNALS
from telepass.loop import run_sites
from telepass.setpoints import _cached_table
from telepass.simulate import site_inputs
from telepass.tdpc import resolve

sys.path.insert(0, str(Path(__file__).parent))
from bench_simulate import median_seconds  # noqa: E402

SOURCE = Path(__file__).parent / "c" / "paper_kernel.c"


def c_run(repeat: int) -> list[float] | None:
    """(median seconds, q_m end, q_s end, H end, damper energy) of the C program, or None."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        binary = Path(tmp) / "paper_kernel"
        subprocess.run([cc, "-O2", "-o", str(binary), str(SOURCE), "-lm"], check=True)
        line = subprocess.run([str(binary), str(repeat)], check=True, capture_output=True,
                              text=True).stdout
    return [float(v) for v in line.split()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    c = c_run(args.repeat)
    if c is None:
        print("no C compiler (cc/gcc) found: skipped")
        return
    sc = telepass.load_scenario("paper")
    result = telepass.simulate(sc, "extended")
    ours = [result.q_m[-1], result.q_s[-1], result.H[-1], result.metrics["damper_energy"]]
    same = [float(a) == b for a, b in zip(ours, c[1:], strict=True)]
    print(f"paper scenario, preset extended, median of {args.repeat} after a warm-up")
    print(f"  C and telepass agree bit for bit on q_m, q_s, H (end) and damper energy: "
          f"{'yes' if all(same) else 'NO ' + str(same)}")
    inputs = site_inputs(sc, resolve(sc.tdpc, "extended"))
    out = np.zeros((len(SIGNALS), sc.n_samples + 1))
    kernel = median_seconds(lambda: run_sites(*inputs, out), args.repeat)
    cached = median_seconds(lambda: telepass.simulate(sc, "extended"), args.repeat)

    def cold():
        _cached_table.cache_clear()
        telepass.simulate(sc, "extended")

    uncached = median_seconds(cold, args.repeat)
    print(f"  C (set-point table, kernel, metric sums)   {c[0] * 1e3:7.2f} ms")
    print(f"  telepass run_sites (the loop) alone        {kernel * 1e3:7.2f} ms "
          f"({kernel / c[0]:.2f} x C)")
    print(f"  telepass simulate(), set-point cached      {cached * 1e3:7.2f} ms "
          f"({cached / c[0]:.2f} x C)")
    print(f"  telepass simulate(), set-point recomputed  {uncached * 1e3:7.2f} ms "
          f"({uncached / c[0]:.2f} x C)")


if __name__ == "__main__":
    main()
