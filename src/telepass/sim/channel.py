"""The communication channel between the sites as a seeded, sample-indexed arrival table.

One packet is sent per sample and direction. Whether and when each packet arrives does not
depend on the plant, so the whole channel is computed before a run, as integer arrays: the
compiled loop only reads `received[n]`, the index of the newest packet the receiver holds at
sample n (-1 before the first arrival; on loss the receiver keeps the last packet). Same seed,
same table; a table recorded from a real network can take its place.

Definitions (one direction, `telepass.config.schema.ChannelDirection`; a scenario's `[channel]`
table gives both, `[channel.forward]` / `[channel.backward]` override it per direction):

- **Delay**: a packet sent at sample i arrives at sample i + d_i and is used from that sample
  on (d = 0: in the same sample, as on the ideal channel). Seconds become samples by rounding to
  the nearest sample, halves up: `floor(t * sample_rate + 0.5 + 1e-9)` (the 1e-9 sample keeps
  decimal inputs such as 1.005 s at 1 kHz at 1005 samples, not 1004).
- **Jitter** adds a per-packet delay: `uniform`, drawn from [-jitter, +jitter] (jitter is the
  half-width); `normal`, with standard deviation jitter; `pareto`, one-sided and heavy-tailed:
  Lomax (Pareto II) with shape 3 and mean jitter. A total delay below zero is clipped to zero (a
  packet cannot arrive before it is sent). With i.i.d. jitter wider than the sample period
  packets overtake each other constantly: uniform +-20 ms around 100 ms at 1 kHz reorders 78 %
  of the packets (RFC 4737: they arrive after a packet sent later; 46 % arrive before their
  immediate predecessor).
- **Loss**: `bernoulli`, each packet lost with probability `loss`; `gilbert-elliott`, a two-state
  chain (every packet lost in the bad state, none in the good one) with long-run loss `loss` and
  mean burst `burst` packets: P(bad -> good) = r = 1 / burst, P(good -> bad) = p = r L / (1 - L).
- **Order**: `fifo`, packets never overtake (each waits for the one before it: a queue, as TCP;
  this adds delay where jitter would reorder); `newest`, the receiver takes the newest packet
  that has arrived and drops the stale ones (UDP with sequence numbers). In the example above
  fifo costs 13 ms of mean delay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from telepass.config.schema import ChannelDirection as Direction
from telepass.config.schema import Scenario
from telepass.sim.delays import to_samples
from telepass.sim.jit import JIT

PARETO_SHAPE = 3.0


@dataclass(frozen=True)
class Arrivals:
    """One direction's table: `received[n]` and the statistics of the packets behind it."""

    received: np.ndarray  # int64, (n_samples,): newest packet held at sample n, or -1
    arrival: np.ndarray  # int64, (n_samples,): sample at which packet i arrives; -1 if lost
    sent: int
    lost: int
    mean_delay: float  # s, over the packets that arrived within the run
    max_delay: float  # s, the same
    reordered: int  # delivered packets that arrived after a packet sent later (RFC 4737)



def _jitter(rng: np.random.Generator, d: Direction, n: int) -> np.ndarray:
    if d.jitter == 0.0:
        return np.zeros(n)
    if d.jitter_distribution == "uniform":
        return rng.uniform(-d.jitter, d.jitter, n)
    if d.jitter_distribution == "normal":
        return rng.normal(0.0, d.jitter, n)
    # Lomax with shape a and scale s has mean s / (a - 1): s = jitter (a - 1)
    return rng.pareto(PARETO_SHAPE, n) * d.jitter * (PARETO_SHAPE - 1.0)


def _losses(rng: np.random.Generator, d: Direction, n: int) -> np.ndarray:
    if d.loss == 0.0:
        return np.zeros(n, dtype=bool)
    if d.loss_model == "bernoulli":
        return rng.random(n) < d.loss
    r = 1.0 / d.burst
    p = r * d.loss / (1.0 - d.loss)
    start_bad = rng.random() < p / (p + r)  # start in the stationary distribution
    return _gilbert_elliott(rng.random(n), p, r, start_bad)


@njit(**JIT)
def _gilbert_elliott(draws, p, r, bad):
    """Lost packets of the two-state chain driven by uniform `draws` (one per packet)."""
    lost = np.empty(draws.shape[0], dtype=np.bool_)
    for i in range(draws.shape[0]):
        lost[i] = bad
        bad = draws[i] >= r if bad else draws[i] < p
    return lost


@lru_cache(maxsize=64)
def arrivals(d: Direction, n_samples: int, sample_rate: float, seed: int,
             stream: int = 0) -> Arrivals:
    """The arrival table of `n_samples` packets (one per sample) in direction `d`.

    `stream` separates the directions' random numbers (0 forward, 1 backward). Cached (the
    run and its metrics read the same table); its arrays are read-only.
    """
    rng = np.random.default_rng([seed, stream])
    lost = _losses(rng, d, n_samples)
    total = np.maximum(d.delay + _jitter(rng, d, n_samples), 0.0)
    arrival, received, inside, reordered = _deliver(to_samples(total, sample_rate), lost,
                                                    d.order == "fifo")
    delays = (arrival[inside] - inside) / sample_rate  # of the packets that arrived in the run
    received.setflags(write=False)
    arrival.setflags(write=False)
    return Arrivals(received=received, arrival=arrival, sent=n_samples,
                    lost=int(lost.sum()),
                    mean_delay=float(delays.mean()) if delays.size else math.nan,
                    max_delay=float(delays.max()) if delays.size else math.nan,
                    reordered=reordered)


@njit(**JIT)
def _deliver(steps, lost, fifo):
    """From each packet's delay in samples and whether it is lost: (arrival, received,
    inside, reordered): the sample each packet arrives at (-1 if lost; fifo: never before
    the one sent before it), the newest packet held at each sample (-1 before the first),
    the packets that arrive within the run, and how many were reordered (RFC 4737: they
    arrive after a packet sent later)."""
    n = steps.shape[0]
    arrival = np.empty(n, dtype=np.int64)
    newest = np.full(n, -1, dtype=np.int64)
    inside = np.empty(n, dtype=np.int64)
    n_inside = 0
    queue = -1  # fifo: the arrival of the last delivered packet
    for i in range(n):
        if lost[i]:
            arrival[i] = -1
            continue
        a = i + steps[i]
        if fifo:
            a = max(a, queue)
            queue = a
        arrival[i] = a
        if 0 <= a < n:  # never write outside `newest`, whatever `steps` holds
            inside[n_inside] = i
            n_inside += 1
            newest[a] = max(newest[a], i)
    reordered = 0
    earliest = np.iinfo(np.int64).max  # the earliest arrival of a packet sent later
    for i in range(n - 1, -1, -1):
        if arrival[i] >= 0:
            if arrival[i] > earliest:
                reordered += 1
            earliest = min(earliest, arrival[i])
    for k in range(1, n):
        newest[k] = max(newest[k], newest[k - 1])
    return arrival, newest, inside[:n_inside], reordered


DIRECTIONS = ("forward", "backward")  # stream 0 and 1 of the scenario's seed


def tables(scenario: Scenario) -> tuple[Arrivals, Arrivals] | None:
    """The forward and backward tables of a run, or None on the ideal channel."""
    if scenario.channel.ideal:
        return None
    n, rate = scenario.n_samples + 1, float(scenario.sample_rate)
    return tuple(arrivals(scenario.channel.direction(name), n, rate, scenario.seed, stream)
                 for stream, name in enumerate(DIRECTIONS))


def channel_tables(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """`received` of the forward and backward channel; empty if ideal (the kernels' form)."""
    found = tables(scenario)
    if found is None:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    return found[0].received, found[1].received


def statistics(scenario: Scenario) -> dict[str, dict[str, float | int]]:
    """Per direction: packets sent and lost, mean and max delay [s], reordered (RFC 4737)."""
    found = tables(scenario)
    n = scenario.n_samples + 1
    if found is None:
        ideal = {"sent": n, "lost": 0, "mean_delay": 0.0, "max_delay": 0.0, "reordered": 0}
        return {name: dict(ideal) for name in DIRECTIONS}
    return {name: {"sent": t.sent, "lost": t.lost, "mean_delay": t.mean_delay,
                   "max_delay": t.max_delay, "reordered": t.reordered}
            for name, t in zip(DIRECTIONS, found, strict=True)}
