"""Real time with n axes: one site's step (sense + command) for dof = 3 beside dof = 1.

    compiled step: sense_into + command_into (1-DOF) / sense_into_nd + command_into_nd (3-DOF)
    whole sample:  Site.sense + receive (the other's datagram: tag, checks) + command,
                   1-DOF (version 3 datagrams) and 3-DOF (version 4)

on the paper scenario (`--set dof=3` for the 3-DOF one; preset `extended`, tdpc.energy
"total"), medians of 7 rounds of N calls each after a warm-up (the compile). Prints the
medians and their ratio; nothing is asserted.
Run: .venv/bin/python benchmarks/bench_realtime_nd.py [--calls N]
"""

from __future__ import annotations

import argparse
import statistics
import time

from telepass.config.loading import load_scenario
from telepass.realtime import Measurement, site_pair
from telepass.realtime.devices_nd import MeasurementND
from telepass.realtime.site_nd import site_pair_nd
from telepass.realtime.step import command_into, sense_into
from telepass.realtime.step_nd import command_into_nd, sense_into_nd


def median_call(fn, calls: int) -> float:
    """Median seconds per call of `fn` over 7 rounds (after one warm-up round)."""
    rounds = []
    for _ in range(8):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        rounds.append((time.perf_counter() - t) / calls)
    return statistics.median(rounds[1:])


def costs(pair, measurements, step, calls: int) -> tuple[float, float]:
    """(compiled sense + command, whole sample) median seconds of the master of `pair`."""
    m, s = pair
    mm, ms = measurements
    sense, command = step
    m.sense(mm)  # a first sample fills the rows the compiled calls read
    m.receive(s.sense(ms))
    m.command()
    s.command()

    def compiled() -> None:
        sense(m._row, m._state, m._meas, m._own)
        command(m._row, m._state, m._own, m._other, m._out)

    def sample() -> None:
        data = s.sense(ms)
        m.sense(mm)
        m.receive(data)
        m.command()
        s.command()

    return median_call(compiled, calls), median_call(sample, calls) / 2  # per site


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5_000)
    args = parser.parse_args()
    one = load_scenario("paper")
    three = load_scenario("paper", {"dof": 3})
    c1, w1 = costs(site_pair(one, "extended"),
                   (Measurement(0.01, 0.0, 1.0), Measurement(0.0, 0.0, 0.5)),
                   (sense_into, command_into), args.calls)
    c3, w3 = costs(site_pair_nd(three, "extended"),
                   (MeasurementND((0.01, 0.002, -0.001), (0.0,) * 3, (1.0, 0.2, 0.0)),
                    MeasurementND((0.0,) * 3, (0.0,) * 3, (0.5, 0.0, 0.1))),
                   (sense_into_nd, command_into_nd), args.calls)
    print(f"compiled sense + command: 1-DOF {c1 * 1e6:.2f} us, 3-DOF {c3 * 1e6:.2f} us "
          f"(x{c3 / c1:.2f})")
    print(f"whole sample per site (sense, codec, command): 1-DOF {w1 * 1e6:.2f} us, 3-DOF "
          f"{w3 * 1e6:.2f} us (x{w3 / w1:.2f})")


if __name__ == "__main__":
    main()
