"""Channel times and analysis inputs far beyond what telepass computes with (issue 18).

A delay of 1e308 s used to overflow int64 in `delays.to_samples`: `run` reported a mean delay
of -0.5 s with exit 0, `order="newest"` corrupted the heap (`_deliver` wrote `newest[a]` for a
negative `a`) and a sweep ended in SIGSEGV. Delay and jitter are bounded in the schema
(`telepass.config.schema.MAX_DELAY`, `MAX_DELAY_SAMPLES`), the drawn total is clipped before the
cast, and `_deliver` drops an arrival outside its array whatever the table holds.
"""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from pydantic import ValidationError

import telepass
from telepass.config.schema import MAX_DELAY, MAX_DELAY_SAMPLES
from telepass.sim.channel import Direction, _deliver, arrivals
from telepass.sim.delays import MAX_STEPS, to_samples


@pytest.mark.parametrize("overrides", [
    {"channel.delay": 1e308}, {"channel.forward.delay": 1e300}, {"channel.delay": 9.2e15},
    {"channel.jitter": 1e308, "channel.jitter_distribution": "normal"},
    {"channel.jitter": 1e308, "channel.jitter_distribution": "pareto"},
])
def test_api_refuses_naming_the_key(overrides):
    key = next(iter(overrides))
    with pytest.raises(telepass.ScenarioError, match=key.replace(".", r"\.")):
        telepass.load_scenario("paper", overrides)
    with pytest.raises(telepass.ScenarioError, match=key.replace(".", r"\.")):
        telepass.design("paper", overrides=overrides, model="sampled")


def test_the_largest_accepted_delay_still_runs_and_reports_it():
    # 3600 s at 1 kHz is far beyond the 1 s run: nothing arrives, and the statistics say so
    # (nan, not a negative delay)
    sc = telepass.load_scenario("paper", {"channel.delay": MAX_DELAY, "channel.order": "newest",
                                          "duration": 1.0,
                                          "environment.segments": [{"start": 0.0,
                                                                    "stiffness": 450.0}]})
    from telepass.sim.channel import statistics
    for stats in statistics(sc).values():
        assert stats["lost"] == 0 and np.isnan(stats["mean_delay"])


def test_rehearse_never_sees_an_overflowing_delay():
    # rehearse() takes a Scenario, and a Scenario with such a delay cannot be made
    with pytest.raises(ValidationError, match="less than or equal to 3600"):
        Direction(delay=9.2e15)
    with pytest.raises(telepass.ScenarioError, match=r"channel\.delay"):
        telepass.load_scenario("paper", {"channel.delay": 9.2e15, "channel.order": "newest"})


def test_api_design_refuses_a_huge_ke_max():
    with pytest.raises(telepass.ScenarioError, match="ke_max: must be a finite stiffness"):
        telepass.design("paper", ke_max=1e308, model="sampled")


def test_to_samples_clips_before_the_cast():
    assert to_samples(1e308, 1000.0) == 2**62
    assert to_samples(np.inf, 1000.0) == 2**62
    assert to_samples(-1e308, 1000.0) == -(2**62)
    np.testing.assert_array_equal(to_samples(np.array([0.0, 1.005, 5e15]), 1000.0),
                                  [0, 1005, int(MAX_STEPS)])


@pytest.mark.parametrize("fifo", [True, False])
@pytest.mark.parametrize("steps", [
    np.full(50, np.iinfo(np.int64).max),  # i + steps wraps to a negative sample
    np.full(50, -7),  # a recorded table may hold anything
    np.arange(50)[::-1] * -3,
])
def test_deliver_never_writes_outside_its_array(fifo, steps):
    n = steps.shape[0]
    arrival, received, inside, _ = _deliver(steps.astype(np.int64), np.zeros(n, np.bool_), fifo)
    assert received.shape == (n,)
    assert ((received >= -1) & (received < n)).all()
    assert (np.diff(received) >= 0).all()
    assert ((arrival[inside] >= 0) & (arrival[inside] < n)).all()
    if steps[0] == np.iinfo(np.int64).max:
        assert (received == -1).all()  # nothing arrives within the run


@given(delay=st.floats(0.0, MAX_DELAY), jitter=st.floats(0.0, MAX_DELAY),
       distribution=st.sampled_from(["uniform", "normal", "pareto"]),
       order=st.sampled_from(["fifo", "newest"]), rate=st.floats(1.0, 1e7),
       loss=st.sampled_from([0.0, 0.3]), n=st.integers(1, 400), seed=st.integers(0, 2**32))
def test_any_accepted_channel_keeps_its_table_inside_the_run(delay, jitter, distribution, order,
                                                             rate, loss, n, seed):
    assume(max(delay, jitter) * rate <= MAX_DELAY_SAMPLES)  # what the schema accepts
    d = Direction(delay=delay, jitter=jitter, jitter_distribution=distribution, order=order,
                  loss=loss)
    table = arrivals(d, n, rate, seed)
    assert ((table.received >= -1) & (table.received < n)).all()
    assert (np.diff(table.received) >= 0).all()
    assert (table.arrival >= -1).all()
    sent = np.arange(n)
    arrived = table.arrival >= 0
    assert (table.arrival[arrived] >= sent[arrived]).all()  # never before it is sent
    assert np.isnan(table.mean_delay) or table.mean_delay >= 0.0
