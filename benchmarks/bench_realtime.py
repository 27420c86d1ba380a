"""Real time: the cost of one compiled site step from Python, and the loopback's timing.

    step: sense_into + command_into (the compiled calls)     target <= 20 us per call
    step: Site.sense + receive + command (with the codec)    printed
    receiver: one datagram checked (HMAC tag), one held() lookup with the pending buffer
      full of 10,000 far-future valid datagrams (at most MAX_PENDING kept)   printed
    loopback, 10 s of the paper scenario at 1 kHz, with and without real-time scheduling:
      p50 / p99 / max lateness per process                   target p99 <= 200 us with SCHED_FIFO
      packets lost (no injected loss)                        target 0
      replay through the offline kernel: largest difference  target <= 1e-9 N

Prints what it measured and whether each target was met; exits 1 when one was not.
Run: .venv/bin/python benchmarks/bench_realtime.py [--duration S] [--calls N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from telepass.config.loading import load_scenario
from telepass.config.presets import resolve
from telepass.realtime import Measurement, site_pair
from telepass.realtime.codec import Receiver, Sender, new_key
from telepass.realtime.loopback import Settings, report, run_loopback
from telepass.realtime.step import command_into, sense_into, state_row
from telepass.sim.sites import initial_state, site_parameters, site_row

STEP_TARGET = 20e-6
P99_TARGET = 200e-6


def step_cost(calls: int) -> tuple[float, float, float]:
    """Median per-call seconds of sense_into, command_into, and a whole Site sample."""
    sc = load_scenario("paper")
    master, _ = site_parameters(sc, resolve(sc.tdpc, "extended"))
    row, state = site_row(master), state_row(initial_state(0.0))
    meas, own, other, out = np.array([0.01, 0.0, 1.0, 0.0]), np.zeros(8), np.zeros(8), np.zeros(3)
    sense_into(row, state, meas, own)
    command_into(row, state, own, other, out)

    def per_call(fn) -> float:
        rounds = []
        for _ in range(7):
            t = time.perf_counter()
            for _ in range(calls):
                fn()
            rounds.append((time.perf_counter() - t) / calls)
        return statistics.median(rounds)

    sense_s = per_call(lambda: sense_into(row, state, meas, own))
    command_s = per_call(lambda: command_into(row, state, own, other, out))
    m, s = site_pair(sc)  # one session key: the datagrams are accepted
    mm, ms = Measurement(0.01, 0.0, 1.0), Measurement(0.0, 0.0, 0.5)

    def sample() -> None:
        data = s.sense(ms)
        m.sense(mm)
        m.receive(data)
        m.command()
        s.command()

    whole = per_call(sample) / 2  # two sites per call
    return sense_s, command_s, whole


def receiver_cost(calls: int) -> tuple[float, float, int]:
    """Median seconds per receive (a valid datagram), per held() under a far-future flood, and
    the pending buffer's size after the flood."""
    key = new_key()
    sender = Sender(key, history=20_000)
    for k in range(20_000):
        sender.record(k, (0.001 * k, 0.1, 2.0, 0.01, 0.0, 0.0, 0.0, 0.0))
    flood = [sender.datagram(k, k) for k in range(10_000, 20_000)]
    data = sender.datagram(5, 5)
    r = Receiver((0.0,) * 8, key)
    for d in flood:
        r.receive(d)
    t = time.perf_counter()
    for _ in range(calls):
        r.receive(data)  # stale after the first: checked in full all the same
    receive_s = (time.perf_counter() - t) / calls
    t = time.perf_counter()
    for k in range(calls):
        r.held(k % 5_000)
    return receive_s, (time.perf_counter() - t) / calls, r.pending


def loopback(duration: float, realtime: bool) -> dict:
    sc = load_scenario("paper", [f"duration={duration}", "environment.segments.1.start="
                                 f"{duration / 2}"])
    settings = Settings(realtime=realtime, watchdog=30.0, peer_timeout=5.0)
    timing, _ = report(sc, settings, run_loopback(sc, settings))
    return timing


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--calls", type=int, default=20_000)
    args = parser.parse_args()
    ok = True
    sense_s, command_s, whole = step_cost(args.calls)
    met = sense_s <= STEP_TARGET and command_s <= STEP_TARGET
    ok &= met
    print(f"step: sense_into {sense_s * 1e6:.2f} us, command_into {command_s * 1e6:.2f} us per "
          f"call (target <= {STEP_TARGET * 1e6:.0f} us: {'met' if met else 'NOT met'}); a whole "
          f"site sample with the codec {whole * 1e6:.1f} us")
    receive_s, held_s, pending = receiver_cost(args.calls)
    print(f"receiver: {receive_s * 1e6:.2f} us per datagram checked; held() under a flood of "
          f"10,000 far-future datagrams {held_s * 1e6:.2f} us ({pending} kept)")
    for realtime in (True, False):
        t = loopback(args.duration, realtime)
        rt = t["realtime_scheduling"]
        lat = ", ".join(f"{role} p50 {t[role]['p50_lateness_s'] * 1e6:.1f} / p99 "
                        f"{t[role]['p99_lateness_s'] * 1e6:.1f} / max "
                        f"{t[role]['max_lateness_s'] * 1e6:.0f} us, {t[role]['deadline_misses']}"
                        f" deadline misses, p99 command {t[role]['p99_command_s'] * 1e6:.0f} us"
                        for role in ("master", "slave"))
        print(f"loopback {args.duration:g} s, real-time scheduling "
              f"{'on' if rt else 'off'} ({t['master']['scheduling']}): {lat}")
        p = t["packets"]
        print(f"  packets sent {p['sent']}, received {p['received']}, lost {p['lost']}, "
              f"reordered {p['reordered']}; late exchanges "
              f"{t['master']['late_exchanges']} / {t['slave']['late_exchanges']}; replay "
              f"difference {t['replay']['max_abs_difference']:.3g} N")
        checks = {"lost == 0": p["lost"] == 0,
                  "replay <= 1e-9 N": t["replay"]["max_abs_difference"] <= 1e-9}
        if rt:
            checks["p99 <= 200 us"] = max(t["master"]["p99_lateness_s"],
                                          t["slave"]["p99_lateness_s"]) <= P99_TARGET
        elif realtime:
            print("  real-time scheduling was not permitted: the p99 target is not checked")
        for name, passed in checks.items():
            print(f"  {name}: {'met' if passed else 'NOT met'}")
            ok &= passed
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
