"""The channel's arrival tables against their definitions and the statistics of their models.

Expected values: a constant delay of D samples delivers packet n - D at sample n; Gilbert-Elliott
with r = 1 / burst and p = r L / (1 - L) has stationary loss L and mean burst 1 / r (the
standard two-state result, research note delay-tdpa.md B.3); the 3-sigma bands account for the
chain's lag-one correlation rho = 1 - p - r, which inflates the variance of the loss estimate
by (1 + rho) / (1 - rho).
"""

import math

import numpy as np
import pytest

from telepass.sim.channel import Direction, arrivals
from telepass.sim.delays import to_samples

RATE = 1000.0


def test_a_constant_delay_delivers_exactly_the_delayed_packet():
    table = arrivals(Direction(delay=0.05), 1000, RATE, seed=0)
    assert (table.received[:50] == -1).all()
    np.testing.assert_array_equal(table.received[50:], np.arange(950))
    assert (table.lost, table.reordered) == (0, 0)
    assert (table.mean_delay, table.max_delay) == pytest.approx((0.05, 0.05))


def test_zero_delay_is_the_same_sample():
    table = arrivals(Direction(), 100, RATE, seed=0)
    np.testing.assert_array_equal(table.received, np.arange(100))


def test_seconds_round_to_the_nearest_sample_halves_up():
    assert 1.005 * RATE < 1005  # the float product is 1004.9999999999999
    assert to_samples(1.005, RATE) == 1005
    assert to_samples(0.0015, RATE) == 2  # half a sample up
    assert to_samples(0.0014, RATE) == 1
    assert to_samples(0.00049, RATE) == 0


def test_gilbert_elliott_loss_and_burst_match_theory():
    L, burst, n = 0.05, 3.0, 1_000_000
    table = arrivals(Direction(loss=L, loss_model="gilbert-elliott", burst=burst), n, RATE, 7)
    lost = table.arrival == -1
    r = 1 / burst
    p = r * L / (1 - L)
    rho = 1 - p - r
    sigma = math.sqrt(L * (1 - L) / n * (1 + rho) / (1 - rho))
    assert abs(lost.mean() - L) < 3 * sigma
    starts = np.flatnonzero(np.diff(lost.astype(int)) == 1)
    ends = np.flatnonzero(np.diff(lost.astype(int)) == -1)
    lengths = ends[ends > starts[0]][:len(starts)] - starts[:len(ends[ends > starts[0]])]
    # burst lengths are geometric with mean 1 / r and variance (1 - r) / r^2
    assert abs(lengths.mean() - burst) < 3 * math.sqrt((1 - r) / r**2 / len(lengths))


def test_bernoulli_loss_rate_and_hold_last():
    table = arrivals(Direction(loss=0.1), 200_000, RATE, seed=3)
    lost = table.arrival == -1
    assert abs(lost.mean() - 0.1) < 3 * math.sqrt(0.1 * 0.9 / 200_000)
    # on loss the receiver keeps the last packet: a lost packet is never the one held
    assert not lost[table.received[table.received >= 0]].any()
    assert (np.diff(table.received) >= 0).all()


@pytest.mark.parametrize("distribution", ["uniform", "normal", "pareto"])
def test_fifo_never_reorders_and_newest_never_goes_back(distribution):
    d = Direction(delay=0.1, jitter=0.02, jitter_distribution=distribution)
    fifo = arrivals(d, 20_000, RATE, seed=1)
    delivered = fifo.arrival[fifo.arrival >= 0]
    assert fifo.reordered == 0 and (np.diff(delivered) >= 0).all()
    newest = arrivals(d.model_copy(update={"order": "newest"}), 20_000, RATE, seed=1)
    assert newest.reordered > 0
    assert (np.diff(newest.received) >= 0).all()


def test_iid_jitter_reorders_about_half_and_fifo_pays_in_delay():
    # uniform +-20 ms around 100 ms at 1 kHz (research note delay-tdpa.md B.2: 46 % arrive
    # before their immediate predecessor, fifo costs +13 ms)
    d = Direction(delay=0.1, jitter=0.02, order="newest")
    newest = arrivals(d, 50_000, RATE, seed=2)
    fifo = arrivals(Direction(delay=0.1, jitter=0.02), 50_000, RATE, seed=2)
    a = newest.arrival
    assert 0.43 < np.count_nonzero(a[1:] < a[:-1]) / newest.sent < 0.49
    assert newest.reordered > 0.7 * newest.sent
    small = arrivals(d, 3000, RATE, seed=2).arrival
    late = [i for i in range(len(small) - 1) if small[i] > small[i + 1:].min()]  # RFC 4737
    assert arrivals(d, 3000, RATE, seed=2).reordered == len(late)
    assert newest.mean_delay == pytest.approx(0.1, abs=1e-3)
    assert 0.010 < fifo.mean_delay - newest.mean_delay < 0.016


def test_jitter_means_and_the_clip_at_zero():
    pareto = arrivals(Direction(delay=0.0, jitter=0.01, jitter_distribution="pareto",
                                order="newest"), 200_000, RATE, seed=4)
    assert pareto.mean_delay == pytest.approx(0.01, rel=0.05)  # Lomax shape 3, mean = jitter
    normal = arrivals(Direction(delay=0.0, jitter=0.01, jitter_distribution="normal",
                                order="newest"), 10_000, RATE, seed=4)
    assert (normal.arrival - np.arange(10_000) >= 0).all()  # never before it was sent


def test_same_seed_same_table_other_seed_other_table():
    d = Direction(delay=0.02, jitter=0.01, loss=0.05, loss_model="gilbert-elliott")
    a, b = arrivals(d, 5000, RATE, seed=11), arrivals(d, 5000, RATE, seed=11)
    np.testing.assert_array_equal(a.received, b.received)
    c = arrivals(d, 5000, RATE, seed=12)
    assert not np.array_equal(a.received, c.received)
    back = arrivals(d, 5000, RATE, seed=11, stream=1)  # the other direction draws apart
    assert not np.array_equal(a.arrival, back.arrival)


def test_scenario_channel_keys_apply_to_both_directions_unless_overridden():
    from telepass.config.loading import load_scenario
    from telepass.errors import ScenarioError

    assert load_scenario("paper").channel.ideal  # no [channel] table: the ideal channel
    sc = load_scenario("paper", ["channel.delay=0.05", "channel.backward.loss=0.1",
                                 "channel.backward.order=newest"])
    forward, backward = sc.channel.direction("forward"), sc.channel.direction("backward")
    assert (forward.delay, forward.loss, forward.order) == (0.05, 0.0, "fifo")
    assert (backward.delay, backward.loss, backward.order) == (0.05, 0.1, "newest")
    assert not sc.channel.ideal
    with pytest.raises(ScenarioError, match="channel.loss"):
        load_scenario("paper", ["channel.loss=1.0"])  # a channel that loses everything
    with pytest.raises(ScenarioError, match="channel.forward.burst"):
        load_scenario("paper", ["channel.forward.burst=0.5"])  # bursts are >= 1 packet


def test_unreachable_gilbert_elliott_losses_are_refused():
    from telepass.config.loading import load_scenario
    from telepass.errors import ScenarioError

    # bursts of 3 packets need a good packet between them on average: loss < 3 / 4
    with pytest.raises(ScenarioError, match="channel.loss: 0.9 is not reachable"):
        load_scenario("paper", ["channel.loss=0.9", "channel.loss_model=gilbert-elliott"])
    with pytest.raises(ScenarioError, match="channel.backward.loss"):
        load_scenario("paper", ["channel.backward.loss=0.6", "channel.burst=1.0",
                                "channel.loss_model=gilbert-elliott"])
    ok = load_scenario("paper", ["channel.loss=0.7", "channel.loss_model=gilbert-elliott"])
    table = arrivals(ok.channel.direction("forward"), 200_000, RATE, seed=5)
    assert abs((table.arrival == -1).mean() - 0.7) < 0.01


def test_delay_statistics_count_only_packets_that_arrived_in_the_run():
    table = arrivals(Direction(delay=0.1, jitter=0.05, order="newest"), 2000, RATE, seed=6)
    arrived = (table.arrival >= 0) & (table.arrival < 2000)
    delays = (table.arrival[arrived] - np.flatnonzero(arrived)) / RATE
    assert table.mean_delay == pytest.approx(delays.mean())
    assert table.max_delay == delays.max() <= 0.15
