"""The n-axis datagram (version 4): its layout, its round trip, and every check of the 1-DOF
receiver (plus the axis count) against datagrams a third process injects on 127.0.0.1.

Expected sizes and sums are hand computations from the layout in `telepass.realtime.codec`'s
docstring; the values are binary fractions, so every sum below is exact.
"""

import math
import select
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from telepass.realtime.codec import (
    FROM_MASTER,
    LAST_OF_TICK,
    ONE_DOF,
    PAYLOAD,
    VERSION,
    VERSION_ND,
    Receiver,
    Sender,
    decode,
    encode,
    fitting_window,
    layout_nd,
    narrow,
    widen,
)

KEY = b"k" * 32


def _payload(k: int, axes: int = 3) -> tuple:
    """PacketND's 9 fields of `axes` components: q, v, F, dH, dK, dR, E_in, E_need, E_sent."""
    n = axes
    q = tuple(0.001 * (k + 1) * (i + 1) for i in range(n))
    v = (0.5,) * n
    F = tuple(2.0 * (i + 1) for i in range(n))
    dH = tuple(0.5 * (k + 1) + i for i in range(n))  # channel i of sample k
    dK = (0.25,) * n
    dR = tuple(0.125 * (i + 1) for i in range(n))
    return q + v + F + dH + dK + dR + (3.0 + k,) * n + (4.0,) * n + (0.0,) * n


def _sender(samples=5, window=3, axes=3, **kwargs) -> Sender:
    s = Sender(KEY, window=window, layout=layout_nd(axes), **kwargs)
    for k in range(samples):
        s.record(k, _payload(k, axes))
    return s


def test_the_layout_sizes_by_hand():
    # 48 header + 8 x (9 fields x 3 + 3 sums x 3 + 2 entries x 9) + 16 tag = 496
    assert layout_nd(3).size(2) == 48 + 8 * (27 + 9 + 18) + 16 == 496
    assert layout_nd(2).size(0) == 48 + 8 * (18 + 6) + 16
    assert ONE_DOF.size(48) == 1312  # version 3 unchanged
    # an Ethernet frame holds 1472 UDP bytes: (1472 - 352) // 72 = 15 entries of 3 axes
    assert fitting_window(layout_nd(3)) == 15 and layout_nd(3).size(15) <= 1472
    assert layout_nd(3).size(16) > 1472
    assert fitting_window(ONE_DOF) == 48
    with pytest.raises(ValueError, match="axes"):
        layout_nd(4)


def test_round_trip_of_three_axes():
    s = _sender()
    data = s.datagram(4, tick=7)
    assert data[:3] == b"TP" + bytes([VERSION_ND]) and data[46] == 3
    assert len(data) == layout_nd(3).size(3)
    d = decode(data, KEY, layout_nd(3))
    assert (d.seq, d.tick, d.sample) == (0, 7, 4)
    assert d.payload == _payload(4)
    # sums per channel over samples 0..4: dH_i = sum(0.5 (k+1) + i) = 7.5 + 5 i
    assert d.sums == (7.5, 12.5, 17.5, 1.25, 1.25, 1.25, 0.625, 1.25, 1.875)
    # window: samples 3, 2, 1, each dH dK dR per channel
    assert d.window.shape == (3, 9)
    assert d.window[0].tolist() == [2.0, 3.0, 4.0, 0.25, 0.25, 0.25, 0.125, 0.25, 0.375]
    assert d.window[2, :3].tolist() == [1.0, 2.0, 3.0]
    beat = decode(s.datagram(None, tick=8), KEY, layout_nd(3))
    assert beat.flags & PAYLOAD == 0 and beat.payload == (0.0,) * 27


def test_a_gap_sums_the_increments_per_channel():
    s = _sender(samples=4, window=2)
    r = Receiver(_payload(-1), KEY, layout=layout_nd(3))
    r.receive(s.datagram(0, 0))
    assert r.held(0) == _payload(0)
    r.receive(s.datagram(3, 3))  # 1 and 2 skipped: their increments from the window
    held = r.held(3)
    # dH_i over samples 1..3: (1 + i) + (1.5 + i) + (2 + i) = 4.5 + 3 i
    assert held[9:18] == (4.5, 7.5, 10.5, 0.75, 0.75, 0.75, 0.375, 0.75, 1.125)
    assert held[:9] == _payload(3)[:9] and held[18:] == _payload(3)[18:]
    assert r.held(4)[9:18] == (0.0,) * 9  # nothing new: no new energy, same readings
    assert r.approximated == 0


def test_a_gap_longer_than_the_window_uses_the_sums():
    s = _sender(samples=6, window=1)
    r = Receiver(_payload(-1), KEY, layout=layout_nd(3))
    r.receive(s.datagram(0, 0))
    r.held(0)
    r.receive(s.datagram(5, 5))
    # dH_0 over samples 1..5: 1 + 1.5 + 2 + 2.5 + 3 = 10 (sums of 0..5 minus sums of 0)
    assert r.held(5)[9] == 10.0 and r.approximated == 1


def test_narrow_and_widen():
    row = tuple(float(c) for c in range(27))  # field f, axis i at 3 f + i
    two = narrow(row, 2)
    assert two[:4] == (0.0, 1.0, 3.0, 4.0) and len(two) == 18
    assert widen(two, 2)[:6] == (0.0, 1.0, 0.0, 3.0, 4.0, 0.0)
    assert widen(narrow(row, 3), 3) == row


def test_round_trip_of_two_axes():
    s = _sender(axes=2)
    d = decode(s.datagram(2, 2), KEY, layout_nd(2))
    assert d.payload == _payload(2, 2) and d.window.shape == (2, 6)


def _flags(to_master: bool) -> int:
    return PAYLOAD | LAST_OF_TICK | (0 if to_master else FROM_MASTER)


def test_every_check_holds_for_version_4():
    lay = layout_nd(3)
    s = _sender()
    good = s.datagram(2, 2)
    r = Receiver(_payload(-1), KEY, from_master=True, layout=lay)
    f = _flags(False)
    p = _payload(2)
    zeros = (0.0,) * 9
    bad = {
        "truncated": good[:-1],
        "oversized": good + b"x",
        "bad_checksum": b"XX" + good[2:],
        "wrong_version": encode(f, 50, 2, 2, p, zeros, version=VERSION_ND + 1, key=KEY,
                                layout=lay),
        "bad_tag": encode(f, 51, 2, 2, p, zeros, key=b"g" * 32, layout=lay),
        "wrong_axes": encode(f, 52, 2, 2, _payload(2, 2), (0.0,) * 6, key=KEY,
                             layout=layout_nd(2)),
        "wrong_direction": encode(_flags(True), 53, 2, 2, p, zeros, key=KEY, layout=lay),
        "wrong_session": encode(f, 54, 2, 2, p, zeros, key=KEY, session=7, layout=lay),
        "non_finite": encode(f, 55, 2, 2, p[:20] + (math.inf,) + p[21:], zeros, key=KEY,
                             layout=lay),
        "out_of_window": encode(f, 56, 10**6, 10**6, p, zeros, key=KEY, layout=lay),
    }
    for kind, data in bad.items():
        assert r.receive(data, 2) is None, kind
        assert getattr(r, kind) == 1, (kind, r.counters())
    # a non-finite window entry, and a version-3 (1-DOF) datagram of the same key
    nan_window = encode(f, 57, 2, 2, p, zeros, np.full(9, np.nan).astype("<f8").tobytes(),
                        key=KEY, layout=lay)
    assert r.receive(nan_window, 2) is None and r.non_finite == 2
    one_dof = encode(f, 58, 2, 2, p[:9], (0.0,) * 3, key=KEY)
    assert one_dof[2] == VERSION and r.receive(one_dof, 2) is None
    assert r.wrong_version == 2 and r.accepted == 0
    assert r.receive(good, 2) is not None and r.accepted == 1
    assert r.receive(good, 2) is None and r.replayed == 1  # its sequence number was seen
    # nothing held before: samples 0..2 summed, dH_i = (0.5 + i) + (1 + i) + (1.5 + i)
    assert r.held(2) == p[:9] + (3.0, 6.0, 9.0, 0.75, 0.75, 0.75, 0.375, 0.75, 1.125) + p[18:]
    # the other way: a version-4 datagram at a 1-DOF receiver is refused
    r1 = Receiver((0.0,) * 9, KEY)
    assert r1.receive(good) is None and r1.accepted == 0


INJECTOR = r"""
import socket, sys
sys.path[:0] = [{src!r}]
from telepass.realtime.codec import Sender, encode, layout_nd, new_key
key, port = bytes.fromhex(sys.argv[1]), int(sys.argv[2])
lay = layout_nd(3)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sender = Sender(key, window=4, layout=lay)
guess = new_key()
def payload(k, v=0.001):
    return (v * k,) * 9 + (0.5,) * 9 + (3.0,) * 9
count = 0
for k in range({samples}):
    sender.record(k, payload(k))
    genuine = sender.datagram(k, k)
    p = payload(k, 50.0)
    hostile = [encode(7, k, k, k, p, (0.0,) * 9, layout=lay),              # no key
               encode(7, k, k, k, p, (0.0,) * 9, key=guess, layout=lay),   # guessed key
               genuine[:-3], genuine + b"x" * 500, b"XX" + genuine[2:],     # lengths, magic
               encode(7, k, k, k, p, (0.0,) * 9, version=5, key=key, layout=lay),
               encode(7, 10**6 + k, k, k, (50.0,) * 18, (0.0,) * 6, key=key,
                      layout=layout_nd(2)),                                  # 2 axes
               encode(3, 10**6 + k, k, k, p, (0.0,) * 9, key=key, layout=lay),  # reflected
               encode(7, 10**6 + k, k, k, (float("nan"),) + p[1:], (0.0,) * 9, key=key,
                      layout=lay),
               encode(7, 10**6 + k, k + 10**6, k + 10**6, p, (0.0,) * 9, key=key,
                      layout=lay)]                                           # far future
    for data in [genuine] + hostile + ([genuine] if k % 2 else []):         # and a replay
        s.sendto(data, ("127.0.0.1", port))
        count += 1
print(count)
"""


def test_a_third_process_gets_only_the_genuine_packets_accepted():
    samples = 200
    key = bytes(range(32))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    sock.bind(("127.0.0.1", 0))
    src = str(Path(__file__).resolve().parents[3] / "src")
    proc = subprocess.Popen([sys.executable, "-c", INJECTOR.format(src=src, samples=samples),
                             key.hex(), str(sock.getsockname()[1])], stdout=subprocess.PIPE,
                            text=True)
    # samples 0 .. samples-1 are within `lead` of sample 0; the far-future ones are not
    r = Receiver((0.0,) * 27, key, lead=samples, layout=layout_nd(3))
    got = []
    try:
        while proc.poll() is None or select.select([sock], [], [], 0.5)[0]:
            if select.select([sock], [], [], 0.5)[0]:
                d = r.receive(sock.recv(65536), now=0)
                if d is not None and d.flags & PAYLOAD:
                    got.append(d.sample)
        sent = int(proc.communicate(timeout=60)[0])
    finally:
        proc.kill()
        sock.close()
    assert sent == samples * 11 + samples // 2
    c = r.counters()
    delivered = sum(c.values()) - c["reordered"] - c["approximated"]
    if delivered == sent:  # nothing dropped by the socket (it would only lower the counts)
        assert c["accepted"] == samples and got == list(range(samples))
        for kind in ("bad_tag", "truncated", "oversized", "bad_checksum", "wrong_version",
                     "wrong_axes", "wrong_direction", "non_finite", "replayed",
                     "out_of_window"):
            assert c[kind] == (2 * samples if kind == "bad_tag" else
                               samples // 2 if kind == "replayed" else samples), (kind, c)
    # whatever got through is genuine: the readings the sender recorded, never 50 or NaN
    assert got == sorted(got) and len(got) == c["accepted"] > 0
    assert r.held()[:9] == (0.001 * got[-1],) * 9
