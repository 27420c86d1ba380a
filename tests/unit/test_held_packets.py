"""A receiver's held packet (`telepass.sim.loop._held`): the held index never goes back, so the
energy it books is the energy sent, once, for any arrival table, monotone or not."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import telepass
from telepass.realtime.rehearse import replay
from telepass.sim.loop import _held
from telepass.sim.sites import Packet

INITIAL = Packet(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@st.composite
def tables(draw):
    n = draw(st.integers(2, 40))
    return draw(st.lists(st.integers(-1, n - 1), min_size=n, max_size=n)), n


@given(tables(), st.integers(0, 2**31))
@settings(max_examples=200, deadline=None)
def test_energy_booked_is_the_energy_sent_once(table_n, seed):
    table, n = table_n
    packets = np.random.default_rng(seed).normal(size=(n, len(Packet._fields)))
    booked = np.zeros(3)
    held = -1
    for index in table:
        packet, held = _held(packets, index, held, INITIAL)
        booked += (packet.dH, packet.dK, packet.dR)
    assert held == max(table)  # the newest ever received, never an older one
    sent = packets[:held + 1, 3:6].sum(axis=0)  # every packet up to the newest, each once
    np.testing.assert_allclose(booked, sent, rtol=0, atol=1e-12)


def test_a_table_that_goes_back_runs_as_its_running_maximum():
    # e.g. a recorded table in which the newest packet is followed by an older one: the
    # receiver keeps the newer packet, so the run is the one of the monotone table
    sc = telepass.load_scenario("paper", {"duration": 0.4, "environment.segments.1.start": 0.2})
    n = sc.n_samples + 1
    rng = np.random.default_rng(7)
    forward, backward = (np.clip(np.arange(n) - 20 + rng.integers(-15, 15, n), -1, None)
                         for _ in range(2))
    assert np.any(np.diff(forward) < 0) and np.any(np.diff(backward) < 0)
    for preset in ("standard", "delayed"):
        wild = replay(sc, preset, forward, backward)
        tame = replay(sc, preset, np.maximum.accumulate(forward),
                      np.maximum.accumulate(backward))
        for name in ("F_m", "F_s", "H", "E_in_m", "E_in_s"):
            np.testing.assert_array_equal(wild[name], tame[name])
