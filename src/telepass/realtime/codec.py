"""The bytes two sites exchange: one datagram per packet, and the receiver that checks them.

Layout (version 3, little-endian, `struct` formats in brackets), 48 + 8 P + 24 + 24 W + 16
bytes, P the number of `telepass.sim.sites.Packet` fields (9 today: 1312 bytes with W = 48):

    offset  size  field
    0       2     magic b"TP"
    2       1     version [B] (3)
    3       1     flags [B]: bit 0 payload (0: a heartbeat, whose payload is zeros), bit 1 the
                  sender's last datagram of its tick, bit 2 sent by the master, bit 3 a hello
                  (`telepass.realtime.hello`: the session start)
    4       8     session [Q]: the sender's session nonce (random, drawn when it starts)
    12      4     seq [I]: the sender's datagram counter (0, 1, 2, ...; heartbeats count)
    16      4     tick [I]: the sender's sample when it sent the datagram
    20      4     sample [I]: the sample whose measurement the payload is
    24      8     sent_ns [q]: the sender's monotonic clock when it made the datagram
    32      8     echo_ns [q]: sent_ns of the newest datagram it accepted from the other (0: none)
    40      4     echo_hold_ns [I]: ns from that datagram's arrival to sent_ns (capped at 2^32-1)
    44      2     window [H]: W, the number of (dH, dK, dR) triples after the sums
    46      2     reserved (0)
    48      8 P   payload [Pd]: the `Packet` fields of that sample in their order (q, v, F, dH,
                  dK, dR, E_in, E_need, ...; SI units: m, m/s, N, J)
    +8 P    24    sums [3d]: dH, dK, dR accumulated over samples 0 .. sample
    +24     24 W  window [3W d]: (dH, dK, dR) of samples sample-1, sample-2, ..., sample-W
    end-16  16    tag: HMAC-SHA256 (`hmac.digest`) of all the bytes before it under the key,
                  truncated to its first 16 bytes

Version 4 (n axes: `telepass.sim.nd.records.PacketND`, `layout_nd(n)`, n = 1 .. 3; a 1-DOF
site sends version 3, unchanged) has the same header except bytes 46-47, axes [H]: n, the
components each field carries. The payload is each `PacketND` field's first n components,
field by field (q_x q_y q_z v_x ... for n = 3; for dH ... E_sent: energy channels 0 .. n-1),
9 n doubles; the sums are dH, dK, dR accumulated per channel (3 n doubles); each of the W
window entries is a sample's dH, dK, dR per channel (3 n doubles): 48 + 8 (12 n + 3 n W) + 16
bytes (3 axes: 352 + 72 W). An Ethernet frame carries 1472 bytes of UDP payload
(1500-byte MTU), beyond which IP fragments the datagram and a lost fragment loses it, so an
n-axis site's window is at most `fitting_window` (15 entries for 3 axes, 25 for 2). A
receiver of n axes refuses a datagram of another version (wrong_version) and, after its tag,
one of another axis count (wrong_axes: a genuine peer of another dof); every other check
below holds as for version 3. The hello stays version 3's.

A hello (flag HELLO; `telepass.realtime.hello`) has the same header (window 0), then

    48      8     echo_session [Q]: the other site's nonce as this one last saw it (0: none yet)
    56      8     start_ns [q]: the master's sample 0 on its own clock (0: not decided yet)
    64      2     n [H]: length of the fingerprint text
    66      n     fingerprint: JSON text, {item: value}
    end-16  16    tag

The payload's format is derived from `Packet`'s fields, so a field appended to `Packet` is
carried without an edit here; both sites must agree on it, so the field names are part of the
hello's fingerprint (`PACKET_LAYOUT`).

Why the tag (version 1 had a CRC-32): a CRC checks integrity, not identity; any local process
could drive the actuators. The key is fresh random bytes the parent gives both sites (the
loopback) or a file both machines hold (`telepass site --key FILE`), so only the peer can make a
datagram the receiver accepts. 16 bytes (128 bits) is the truncation NIST SP 800-107 and RFC
2104 allow with a wide margin (a forgery succeeds with probability 2^-128 per try). The tag also
covers what the CRC did: a flipped bit fails it.

Why the session nonce and the sequence window: a key file lives longer than a session, so a
datagram recorded in an earlier session carries a valid tag; the nonce (each site's own, made
fresh by the hello's challenge and answer) makes it `wrong_session`. Inside a session a datagram
sent again is `replayed`: the receiver remembers the sequence numbers of a window of datagrams
(as IPsec's anti-replay window, RFC 4303 section 3.4.3) and refuses one seen or older than it.

Why the timestamps: each site keeps its own monotonic clock; from a datagram that echoes one of
its own, a site measures the round trip, `now - echo_ns - echo_hold_ns`, without a common clock
(as NTP, RFC 5905); half of it is the one-way delay estimate `timing.json` reports.

Why the window: when packets are lost or overtaken, the offline kernel's receiver adds the energy
increments of every packet it skipped (`telepass.sim.loop._held`). A live receiver can do the same,
bit for bit, when it skipped at most W packets: the newest packet carries the increments of the
W samples before it. For a longer gap it uses the difference of the accumulated sums (exact to
rounding) and counts it (`Receiver.approximated`).

The receiver rejects, and counts (`Receiver.counters()`, timing.json), a datagram that:
wrong_axes: (version 4) carries another number of axes than the receiver's;
wrong_address: came from another address than the peer's (counted by the site's loop);
truncated: is shorter than its header says; oversized: is longer; bad_checksum: its magic is
not b"TP"; wrong_version; bad_tag: not made with the key (forged, corrupted, another key);
wrong_direction: a master's datagram at the master, or a slave's at the slave (reflected);
wrong_session: not of the peer's session nonce (an earlier session's); replayed: a sequence
number seen or older than the window; out_of_window: its tick or sample is more than
`reach + lead` samples before the receiver's current sample or more than `lead` after it (a
genuine one cannot be); non_finite: NaN or inf in the payload, the sums or the window;
pending_full: the buffer of packets not yet used is at `MAX_PENDING` (the farthest-future one
goes); stale: its sample is not newer than the packet already held (overtaken by a newer one).
"""

from __future__ import annotations

import functools
import hmac
import json
import math
import secrets
import struct
import time
from array import array
from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from telepass.sim.sites import Packet

VERSION = 3  # the 1-DOF layout (`Packet`)
VERSION_ND = 4  # n axes (`PacketND`, `layout_nd`)
MAGIC = b"TP"
DEFAULT_WINDOW = 48
PAYLOAD = 1
LAST_OF_TICK = 2
FROM_MASTER = 4
HELLO = 8
TAG_BYTES = 16  # HMAC-SHA256 truncated to 128 bits (see above)
KEY_BYTES = 32  # a session key: as long as the hash's output
MIN_KEY_BYTES = 16  # a key file holds at least this many bytes (128 bits)
MAX_PENDING = 4096  # packets received and not yet used (a site's later samples, a burst)
REPLAY_WINDOW = 8192  # sequence numbers remembered (at least; see Receiver)
REJECTIONS = ("wrong_address", "truncated", "oversized", "bad_checksum", "wrong_version",
              "bad_tag", "wrong_direction", "wrong_session", "replayed", "out_of_window",
              "non_finite", "pending_full", "stale", "wrong_axes")

_HEADER = struct.Struct("<2sBBQIIIqqIHH")
HEADER_BYTES = _HEADER.size  # 48
_HOLD_MAX = 2**32 - 1


class Layout:
    """What follows a datagram's header for one packet record: `version` 3 (`Packet`, one
    float per field, `axes` 0) or 4 (`PacketND`, the first `axes` components of each field).

    `fields`: the payload's fields in order; `P` floats in the payload, `E` = 3 x (floats
    per field) the width of the increments block (dH, dK, dR, each per axis or channel) that
    starts at payload column `DH`, of the sums and of each window entry.
    """

    def __init__(self, version: int, fields: tuple[str, ...], axes: int = 0):
        per = max(axes, 1)
        self.version, self.fields, self.axes = version, tuple(fields), axes
        self.P, self.E = len(self.fields) * per, 3 * per
        i = self.fields.index("dH")
        if self.fields[i:i + 3] != ("dH", "dK", "dR"):
            raise ImportError(f"{self.fields}: dH, dK, dR must be consecutive fields")
        self.DH = i * per
        self.body = struct.Struct(f"<{self.P}d{self.E}d")
        self.zeros = (0.0,) * (self.P + self.E)

    def size(self, window: int, axes: int | None = None) -> int:
        """Bytes of a datagram with `window` entries (version 4: of `axes` axes, the
        header's, which may differ from this layout's)."""
        per = max(self.axes if axes is None or not self.axes else axes, 1)
        floats = (len(self.fields) + 3 + 3 * window) * per
        return HEADER_BYTES + 8 * floats + TAG_BYTES

    def __repr__(self):
        return f"Layout(version {self.version}, {self.axes} axes)"


ONE_DOF = Layout(VERSION, Packet._fields)
PACKET_LAYOUT = ONE_DOF.fields  # the payload's fields, in order
P = ONE_DOF.P
DH = ONE_DOF.DH  # dH, dK, dR: the increments a receiver sums over a gap
_BODY = ONE_DOF.body
FIXED_BYTES = ONE_DOF.size(0)  # a datagram with W = 0


@functools.cache
def layout_nd(axes: int) -> Layout:
    """Version 4's layout for `axes` (1 .. N_AXES) axes: each `PacketND` field's first `axes`
    components (its energy channels for dH ... E_sent)."""
    from telepass.sim.nd import N_AXES
    from telepass.sim.nd.records import PacketND

    if not 1 <= axes <= N_AXES:
        raise ValueError(f"axes: {axes}, a datagram carries 1 to {N_AXES} axes")
    return Layout(VERSION_ND, PacketND._fields, axes)


UDP_PAYLOAD = 1472  # bytes of a UDP datagram in one 1500-byte Ethernet frame (IPv4)


def fitting_window(layout: Layout, window: int = DEFAULT_WINDOW) -> int:
    """`window`, or fewer entries if its datagram would not fit in one Ethernet frame."""
    room = (UDP_PAYLOAD - layout.size(0)) // (8 * layout.E)
    return max(0, min(window, room))


def narrow(row, axes: int) -> tuple:
    """A `PacketND` row (N_AXES floats per field) as the payload of `layout_nd(axes)`."""
    from telepass.sim.nd import N_AXES

    if axes == N_AXES:  # every component: the row itself
        return tuple(row.tolist()) if isinstance(row, np.ndarray) else tuple(map(float, row))
    return tuple(float(row[f * N_AXES + i]) for f in range(len(row) // N_AXES)
                 for i in range(axes))


def widen(payload, axes: int) -> tuple:
    """The inverse of `narrow`: the axes a datagram does not carry are 0."""
    from telepass.sim.nd import N_AXES

    if axes == N_AXES:
        return tuple(payload)
    pad = (0.0,) * (N_AXES - axes)
    return tuple(v for f in range(len(payload) // axes)
                 for v in (*payload[f * axes:(f + 1) * axes], *pad))


def new_key() -> bytes:
    """A fresh random session key."""
    return secrets.token_bytes(KEY_BYTES)


def new_nonce() -> int:
    """A fresh random session nonce (never 0: 0 is the step API's fixed session)."""
    return secrets.randbits(64) or 1


def datagram_bytes(window: int, layout: Layout = ONE_DOF) -> int:
    """Size of a datagram with a window of `window` entries."""
    return layout.size(window)


def tag(key: bytes, data) -> bytes:
    """The first TAG_BYTES of HMAC-SHA256(key, data)."""
    return hmac.digest(key, data, "sha256")[:TAG_BYTES]


class Header(NamedTuple):
    magic: bytes
    version: int
    flags: int
    session: int
    seq: int
    tick: int
    sample: int
    sent_ns: int
    echo_ns: int
    echo_hold_ns: int
    window: int
    axes: int  # version 4: the axes of each field; version 3: reserved, 0


class Decoded(NamedTuple):
    flags: int
    seq: int
    tick: int
    sample: int
    payload: tuple  # the Packet fields (version 4: `layout_nd(axes)`'s P floats)
    sums: tuple  # 3 floats (version 4: E, dH, dK, dR per channel)
    window: np.ndarray  # (W, E): (dH, dK, dR) of samples sample-1, ..., sample-W
    session: int = 0
    sent_ns: int = 0
    echo_ns: int = 0
    echo_hold_ns: int = 0


def header(flags: int, seq: int, tick: int, sample: int, window: int, version: int = VERSION,
           session: int = 0, sent_ns: int = 0, echo_ns: int = 0, echo_hold_ns: int = 0,
           axes: int = 0) -> bytes:
    """The 48 header bytes."""
    return _HEADER.pack(MAGIC, version, flags, session, seq, tick, sample, sent_ns, echo_ns,
                        min(max(echo_hold_ns, 0), _HOLD_MAX), window, axes)


def encode(flags: int, seq: int, tick: int, sample: int = 0, payload: tuple = (),
           sums: tuple = (), window: bytes = b"", version: int | None = None, *,
           key: bytes = b"", session: int = 0, sent_ns: int = 0, echo_ns: int = 0,
           echo_hold_ns: int = 0, layout: Layout = ONE_DOF) -> bytes:
    """One datagram of `layout`, tagged with `key` (without one, no receiver accepts it); a
    heartbeat (no PAYLOAD flag) needs no payload. `window`: the packed little-endian doubles
    of the entries, newest first. `version` (tests): another number in the header."""
    body = layout.body.pack(*(payload + sums if flags & PAYLOAD else layout.zeros))
    data = header(flags, seq, tick, sample, len(window) // (8 * layout.E),
                  layout.version if version is None else version, session, sent_ns,
                  echo_ns, echo_hold_ns, layout.axes) + body + window
    return data + tag(key, data)


class CodecError(ValueError):
    """A datagram the receiver refuses; `kind` is the counter it goes to."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def check(data: bytes, key: bytes, length: int | None = None, layout: Layout = ONE_DOF
          ) -> Header:
    """The header of a datagram of `layout` and `length` bytes (None: as its window and axes
    say) tagged with `key`, or CodecError(kind): truncated, oversized, bad_checksum (the
    magic), wrong_version, bad_tag or (version 4) wrong_axes: a genuine datagram of another
    axis count (the axes are checked after the tag: a forged one is bad_tag)."""
    if len(data) < HEADER_BYTES + TAG_BYTES:
        raise CodecError("truncated", f"{len(data)} bytes, shorter than a header and a tag")
    h = Header(*_HEADER.unpack_from(data))
    expected = layout.size(h.window, h.axes) if length is None else length
    if len(data) != expected:
        kind = "truncated" if len(data) < expected else "oversized"
        raise CodecError(kind, f"{len(data)} bytes, the header says {expected}")
    if h.magic != MAGIC:
        raise CodecError("bad_checksum", "the magic is not b'TP'")
    if h.version != layout.version:
        raise CodecError("wrong_version",
                         f"version {h.version}, this receiver reads {layout.version}")
    view = memoryview(data)
    if not hmac.compare_digest(view[-TAG_BYTES:], tag(key, view[:-TAG_BYTES])):
        raise CodecError("bad_tag", "the tag does not match the key")
    if layout.axes and h.axes != layout.axes:
        raise CodecError("wrong_axes", f"{h.axes} axes, this receiver reads {layout.axes}")
    return h


def decode(data: bytes, key: bytes = b"", layout: Layout = ONE_DOF) -> Decoded:
    """The fields of a datagram of `layout` tagged with `key`, or CodecError(kind)
    (`check`)."""
    h = check(data, key, layout=layout)
    body = layout.body.unpack_from(data, HEADER_BYTES)
    n, e = h.window, layout.E
    window = np.frombuffer(data, "<f8", e * n, HEADER_BYTES + layout.body.size).reshape(n, e)
    return Decoded(h.flags, h.seq, h.tick, h.sample, body[:layout.P], body[layout.P:], window,
                   h.session, h.sent_ns, h.echo_ns, h.echo_hold_ns)


@dataclass(frozen=True)
class Hello:
    """A hello's fields (`telepass.realtime.hello`: the session start)."""

    master: bool
    session: int
    seq: int
    sent_ns: int
    echo_ns: int
    echo_hold_ns: int
    echo_session: int
    start_ns: int
    info: dict


_HELLO_BODY = struct.Struct("<QqH")


def encode_hello(key: bytes, master: bool, session: int, seq: int, echo: tuple[int, int],
                 echo_session: int, start_ns: int, info: dict, clock=time.monotonic_ns
                 ) -> bytes:
    """A hello datagram; `echo`: (the other's newest hello's sent_ns, our clock at its
    arrival), (0, 0) when none came."""
    text = json.dumps(info, sort_keys=True, separators=(",", ":")).encode()
    now = clock()
    data = header(HELLO | (FROM_MASTER if master else 0), seq, 0, 0, 0, session=session,
                  sent_ns=now, echo_ns=echo[0], echo_hold_ns=now - echo[1] if echo[0] else 0)
    data += _HELLO_BODY.pack(echo_session, start_ns, len(text)) + text
    return data + tag(key, data)


def decode_hello(data: bytes, key: bytes) -> Hello:
    """A hello's fields, or CodecError(kind) as `codec.check` raises it."""
    if len(data) < HEADER_BYTES + _HELLO_BODY.size + TAG_BYTES:
        raise CodecError("truncated", f"{len(data)} bytes, shorter than a hello")
    n = _HELLO_BODY.unpack_from(data, HEADER_BYTES)[2]
    h = check(data, key, HEADER_BYTES + _HELLO_BODY.size + n + TAG_BYTES)
    echo_session, start_ns, _ = _HELLO_BODY.unpack_from(data, HEADER_BYTES)
    try:
        info = json.loads(data[HEADER_BYTES + _HELLO_BODY.size:-TAG_BYTES])
    except ValueError:  # tagged with the key, yet not JSON: a peer of another build
        raise CodecError("wrong_version", "a hello whose fingerprint is not JSON") from None
    return Hello(bool(h.flags & FROM_MASTER), h.session, h.seq, h.sent_ns, h.echo_ns,
                 h.echo_hold_ns, echo_session, start_ns, info if isinstance(info, dict) else {})


def no_energy(row: tuple, layout: Layout = ONE_DOF) -> tuple:
    """A packet's readings with zero energy increments (nothing new arrived)."""
    i, e = layout.DH, layout.E
    return row[:i] + (0.0,) * e + row[i + e:]


class Receiver:
    """One site's inbound side: checks datagrams and forms the packet the site holds.

    `receive` takes datagrams as they come; `held` (once per sample, before the command) returns
    the packet to use, as `telepass.sim.loop._held` forms it from the newest packet received.
    `key`: the key; `from_master`: whether the other site is the master; `reach`: the
    largest delay of the channel [samples]; `lead`: how far the other site's clock may be
    ahead or behind [samples]. Together they bound the ticks and samples accepted. `session`:
    the other site's session nonce (`hello`; 0 in the step API); `layout`: the datagrams'
    (version 3, 1-DOF, or `layout_nd(axes)`: others are wrong_version or wrong_axes). The
    replay window remembers
    at least 2 (reach + 2 lead) sequence numbers: a sender sends at most about two datagrams
    per tick (a packet, or a heartbeat, and the ones a channel bunches), and a genuine one is
    at most reach + 2 lead ticks older than the newest.
    """

    def __init__(self, initial: tuple, key: bytes, from_master: bool = True, reach: int = 0,
                 lead: int = 1000, session: int = 0, clock=time.monotonic_ns,
                 layout: Layout = ONE_DOF):
        if not isinstance(key, bytes | bytearray) or not key:
            raise ValueError("key: the session key must be non-empty bytes")
        self.layout = layout
        self.initial = initial  # held before the first arrives (`telepass.sim.sites.at_rest`)
        self.key = bytes(key)
        self.from_master = from_master
        self.reach, self.lead = int(reach), int(lead)
        self.session = session
        self.clock = clock
        self.accepted = self.heartbeats = self.hellos = 0
        for kind in REJECTIONS:
            setattr(self, kind, 0)
        self.reordered = 0  # accepted or stale payloads that came after a later sample (RFC 4737)
        self.approximated = 0  # gaps longer than the window: energies from the sums
        self.held_sample = -1
        self.last_tick = -1  # the newest tick a datagram of the other site was sent at
        self.last_of_tick = -1  # the newest tick whose last datagram arrived
        self.newest_seen = -1
        self.arrived: list[int] = []  # samples of the payloads received, in order
        self.round_trips = array("q")  # ns, from the datagrams that echoed one of ours
        self.echo = (0, 0)  # (the other's sent_ns, our clock at its arrival) of the newest
        self._seen = np.full(max(REPLAY_WINDOW, 2 * (self.reach + 2 * self.lead)), -1,
                             dtype=np.int64)
        self._top_seq = -1
        self._held_row: tuple = ()
        self._held_sums: tuple = (0.0,) * layout.E
        self._pending: dict[int, Decoded] = {}  # sample -> Decoded, newer than held
        self._order: list[int] = []  # the keys of _pending, sorted
        self._widest = 0  # the longest window pending

    @property
    def pending(self) -> int:
        """Packets received and not yet used (at most MAX_PENDING)."""
        return len(self._order)

    def reject(self, kind: str) -> None:
        """Count one datagram refused as `kind` (one of REJECTIONS)."""
        setattr(self, kind, getattr(self, kind) + 1)

    def _replayed(self, seq: int) -> bool:
        """RFC 4303's anti-replay check, and the sequence number remembered when new."""
        seen = self._seen
        if seq <= self._top_seq - seen.size or seen[seq % seen.size] == seq:
            return True
        seen[seq % seen.size] = seq
        self._top_seq = max(self._top_seq, seq)
        return False

    def receive(self, data: bytes, now: int | None = None) -> Decoded | None:
        """Check one datagram arriving at sample `now` (None: no window check); the decoded
        one, or None when it was rejected (and counted). A valid hello (the session start,
        sent again until the other site starts) is counted and left alone."""
        if len(data) > 3 and data[3] & HELLO:
            try:
                decode_hello(data, self.key)
            except CodecError as exc:
                self.reject(exc.kind)
                return None
            self.hellos += 1
            return None
        try:
            d = decode(data, self.key, self.layout)
        except CodecError as exc:
            self.reject(exc.kind)
            return None
        if bool(d.flags & FROM_MASTER) != self.from_master:
            self.reject("wrong_direction")
            return None
        if d.session != self.session:
            self.reject("wrong_session")
            return None
        payload = d.flags & PAYLOAD
        if now is not None:
            lo, hi = now - self.reach - self.lead, now + self.lead
            if not lo <= d.tick <= hi or (payload and not lo <= d.sample <= hi):
                self.reject("out_of_window")
                return None
        if payload and not (all(map(math.isfinite, d.payload + d.sums))
                            and np.isfinite(d.window).all()):
            self.reject("non_finite")
            return None
        if self._replayed(d.seq):
            self.reject("replayed")
            return None
        arrived = self.clock()
        if d.echo_ns:
            self.round_trips.append(arrived - d.echo_ns - d.echo_hold_ns)
        if d.sent_ns >= self.echo[0]:
            self.echo = (d.sent_ns, arrived)
        self.last_tick = max(self.last_tick, d.tick)
        if d.flags & LAST_OF_TICK:
            self.last_of_tick = max(self.last_of_tick, d.tick)
        if not payload:
            self.heartbeats += 1
            return d
        self.arrived.append(d.sample)
        if d.sample < self.newest_seen:
            self.reordered += 1
        self.newest_seen = max(self.newest_seen, d.sample)
        if d.sample <= self.held_sample or d.sample in self._pending:
            self.stale += 1
            return None
        order = self._order
        if len(order) >= MAX_PENDING:  # the farthest-future packet goes
            self.pending_full += 1
            if d.sample > order[-1]:
                return None
            del self._pending[order.pop()]
        self.accepted += 1
        self._pending[d.sample] = d
        order.insert(bisect_left(order, d.sample), d.sample)
        self._widest = max(self._widest, len(d.window))
        return d

    def held(self, now: int | None = None) -> tuple:
        """The packet the site holds of the other at sample `now` (the Packet fields), as
        `telepass.sim.loop._held` forms it: the newest received, of a sample not after `now` (a
        site running late may have packets of the other's later samples: they wait); its
        energy increments summed with those of the packets it skipped; zero increments when
        nothing new arrived."""
        order = self._order
        used = len(order) if now is None else bisect_right(order, now)
        if not used:
            if self.held_sample < 0:
                return self.initial
            return no_energy(self._held_row, self.layout)
        index = order[used - 1]
        d = self._pending[index]
        row = d.payload
        previous = self.held_sample
        if index == previous + 1:
            packet = row
        else:
            i, e = self.layout.DH, self.layout.E
            entries = self._increments(previous + 1, index)
            if entries is not None:
                summed = [0.0] * e  # each component from 0, in sample order (`loop._held`)
                for t in entries:
                    for j in range(e):
                        summed[j] += t[j]
            else:
                self.approximated += 1
                before = self._held_sums
                summed = [d.sums[j] - before[j] for j in range(e)]
            packet = row[:i] + tuple(summed) + row[i + e:]
        self.held_sample, self._held_row, self._held_sums = index, row, d.sums
        for j in order[:used]:
            del self._pending[j]
        del order[:used]
        return packet

    def _increments(self, first: int, last: int) -> list | None:
        """(dH, dK, dR) (each per channel) of samples first .. last from the pending datagrams,
        or None when one of them is in none (a gap longer than the windows). Each sample looks
        at most at the pending packets of the next `_widest` samples."""
        found = []
        pending, order = self._pending, self._order
        for j in range(first, last + 1):
            d = pending.get(j)
            if d is not None:
                found.append(d.payload[self.layout.DH:self.layout.DH + self.layout.E])
                continue
            for i in range(bisect_left(order, j + 1), len(order)):
                sample = order[i]
                if sample - 1 - j >= self._widest:
                    return None
                window = pending[sample].window
                if sample - 1 - j < len(window):
                    found.append(tuple(float(v) for v in window[sample - 1 - j]))
                    break
            else:
                return None
        return found

    def counters(self) -> dict[str, int]:
        names = ("accepted", "heartbeats", "hellos", *REJECTIONS, "reordered", "approximated")
        return {name: getattr(self, name) for name in names}


class Sender:
    """One site's outbound side: its recent packets (a ring of `history` samples: enough for
    the window and for the longest the channel holds a packet back), their sums and windows,
    tagged with the `key` and its `session` nonce. `echo_from`: the receiver whose newest
    accepted datagram each datagram echoes (None: none)."""

    def __init__(self, key: bytes, window: int = DEFAULT_WINDOW, from_master: bool = True,
                 history: int = 65_536, session: int = 0, echo_from: Receiver | None = None,
                 clock=time.monotonic_ns, layout: Layout = ONE_DOF):
        self.key = bytes(key)
        self.layout = layout
        self.window = window
        self.from_master = from_master
        self.history = max(history, window + 1)
        self.session = session
        self.echo_from = echo_from
        self.clock = clock
        self.seq = 0
        self.samples = 0
        self._payloads = np.zeros((self.history, layout.P))
        self._sums = np.zeros((self.history, layout.E))

    def record(self, sample: int, payload: tuple) -> None:
        """Book this site's packet of `sample` (samples come in order, 0, 1, 2, ...)."""
        if sample != self.samples:
            raise ValueError(f"sample {sample} out of order (expected {self.samples})")
        i = sample % self.history
        self._payloads[i] = payload
        s = self._sums[i]
        d = self.layout.DH
        if sample:  # in order, as the offline receiver adds them
            before = self._sums[(sample - 1) % self.history]
            for j in range(self.layout.E):
                s[j] = before[j] + payload[d + j]
        else:
            for j in range(self.layout.E):
                s[j] = 0.0 + payload[d + j]
        self.samples += 1

    def payload(self, sample: int) -> tuple:
        if not self.samples - self.history <= sample < self.samples:
            raise IndexError(f"sample {sample} is not in the sender's history")
        return tuple(self._payloads[sample % self.history].tolist())

    def _stamps(self) -> dict:
        now = self.clock()
        echo_ns, arrived = self.echo_from.echo if self.echo_from is not None else (0, 0)
        return {"key": self.key, "session": self.session, "sent_ns": now, "echo_ns": echo_ns,
                "echo_hold_ns": now - arrived if echo_ns else 0}

    def datagram(self, sample: int | None, tick: int, last: bool = True) -> bytes:
        """The datagram of packet `sample` (None: a heartbeat), sent at `tick`."""
        flags = (LAST_OF_TICK if last else 0) | (FROM_MASTER if self.from_master else 0)
        seq, self.seq = self.seq, self.seq + 1
        layout = self.layout
        if sample is None:
            return encode(flags, seq, tick, layout=layout, **self._stamps())
        payload = self.payload(sample)
        DH, E = layout.DH, layout.E  # noqa: N806 - the increments' columns
        lo, hi = max(sample - self.window, 0) % self.history, sample % self.history
        if lo <= hi:  # contiguous in the ring
            rows = self._payloads[lo:hi, DH:DH + E][::-1]
        else:
            rows = self._payloads[np.arange(sample - 1, sample - self.window - 1, -1)
                                  % self.history, DH:DH + E]
        window = rows.astype("<f8", copy=False).tobytes()
        return encode(flags | PAYLOAD, seq, tick, sample, payload,
                      tuple(self._sums[sample % self.history].tolist()), window,
                      layout=layout, **self._stamps())
