"""The bytes two sites exchange: one datagram per packet, and the receiver that checks them.

Layout (version 1, little-endian, `struct` formats in brackets), 20 + 64 + 24 + 24 W + 4 bytes:

    offset  size  field
    0       2     magic b"TP"
    2       1     version [B] (1)
    3       1     flags [B]: bit 0 payload (0: a heartbeat, whose payload is zeros), bit 1 the
                  sender's last datagram of its tick, bit 2 sent by the master
    4       4     seq [I]: the sender's datagram counter (0, 1, 2, ...; heartbeats count)
    8       4     tick [I]: the sender's sample when it sent the datagram
    12      4     sample [I]: the sample whose measurement the payload is
    16      2     window [H]: W, the number of (dH, dK, dR) triples after the sums
    18      2     reserved (0)
    20      64    payload [8d]: the `telepass.sim.sites.Packet` fields q, v, F, dH, dK, dR, E_in,
                  E_need of that sample (SI units: m, m/s, N, J)
    84      24    sums [3d]: dH, dK, dR accumulated over samples 0 .. sample
    108     24 W  window [3W d]: (dH, dK, dR) of samples sample-1, sample-2, ..., sample-W
    end-4   4     CRC-32 [I] (zlib.crc32) of all the bytes before it

Why the window: when packets are lost or overtaken, the offline kernel's receiver adds the energy
increments of every packet it skipped (`telepass.sim.loop._held`). A live receiver can do the same,
bit for bit, when it skipped at most W packets: the newest packet carries the increments of the
W samples before it. For a longer gap it uses the difference of the accumulated sums (exact to
rounding) and counts it (`Receiver.approximated`). The default W = 48 keeps a datagram at
1264 bytes, inside one Ethernet frame.

The receiver rejects, and counts, a datagram that is truncated (or of the wrong length), whose
magic or CRC is wrong (bad checksum), of another version, or stale: its sample is not newer than
the packet already held (a duplicate, or overtaken by a newer one).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

VERSION = 1
MAGIC = b"TP"
DEFAULT_WINDOW = 48
PAYLOAD = 1
LAST_OF_TICK = 2
FROM_MASTER = 4

_HEADER = struct.Struct("<2sBBIIIHH")
_BODY = struct.Struct("<8d3d")
_CRC = struct.Struct("<I")
HEADER_BYTES = _HEADER.size  # 20
FIXED_BYTES = _HEADER.size + _BODY.size + _CRC.size  # 112: a datagram with W = 0
_ZEROS = (0.0,) * 11


def datagram_bytes(window: int) -> int:
    """Size of a datagram with a window of `window` triples."""
    return FIXED_BYTES + 24 * window


class Decoded(NamedTuple):
    flags: int
    seq: int
    tick: int
    sample: int
    payload: tuple  # 8 floats (the Packet fields)
    sums: tuple  # 3 floats
    window: np.ndarray  # (W, 3): (dH, dK, dR) of samples sample-1, ..., sample-W


def encode(flags: int, seq: int, tick: int, sample: int = 0, payload: tuple = (),
           sums: tuple = (), window: bytes = b"", version: int = VERSION) -> bytes:
    """One datagram; a heartbeat (no PAYLOAD flag) needs no payload. `window`: the packed
    little-endian doubles of the triples, newest first."""
    body = _BODY.pack(*(payload + sums if flags & PAYLOAD else _ZEROS))
    data = _HEADER.pack(MAGIC, version, flags, seq, tick, sample, len(window) // 24, 0) + body \
        + window
    return data + _CRC.pack(zlib.crc32(data))


class CodecError(ValueError):
    """A datagram the receiver refuses; `kind` is the counter it goes to."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def decode(data: bytes) -> Decoded:
    """The fields of a datagram, or CodecError(kind) with kind truncated, bad_checksum or
    wrong_version."""
    if len(data) < FIXED_BYTES:
        raise CodecError("truncated", f"{len(data)} bytes, a datagram has at least {FIXED_BYTES}")
    magic, version, flags, seq, tick, sample, n, _ = _HEADER.unpack_from(data)
    if len(data) != datagram_bytes(n):
        raise CodecError("truncated", f"{len(data)} bytes, the header says {datagram_bytes(n)}")
    if magic != MAGIC or _CRC.unpack_from(data, len(data) - 4)[0] != zlib.crc32(
            memoryview(data)[:-4]):
        raise CodecError("bad_checksum", "the magic or the CRC-32 does not match")
    if version != VERSION:
        raise CodecError("wrong_version", f"version {version}, this receiver reads {VERSION}")
    body = _BODY.unpack_from(data, HEADER_BYTES)
    window = np.frombuffer(data, "<f8", 3 * n, HEADER_BYTES + _BODY.size).reshape(n, 3)
    return Decoded(flags, seq, tick, sample, body[:8], body[8:], window)


@dataclass
class Receiver:
    """One site's inbound side: checks datagrams and forms the packet the site holds.

    `receive` takes datagrams as they come; `held` (once per sample, before the command) returns
    the packet to use, as `telepass.sim.loop._held` forms it from the newest packet received.
    """

    initial: tuple  # the packet held before the first arrives (`telepass.sim.sites.at_rest`)
    accepted: int = 0
    heartbeats: int = 0
    truncated: int = 0
    bad_checksum: int = 0
    wrong_version: int = 0
    stale: int = 0
    reordered: int = 0  # accepted or stale payloads that came after a later sample (RFC 4737)
    approximated: int = 0  # gaps longer than the window: energies from the sums
    held_sample: int = -1
    last_tick: int = -1  # the newest tick a datagram of the other site was sent at
    last_of_tick: int = -1  # the newest tick whose last datagram arrived
    newest_seen: int = -1
    arrived: list = field(default_factory=list)  # samples of the payloads received, in order
    _held_row: tuple = ()
    _held_sums: tuple = (0.0, 0.0, 0.0)
    _pending: dict = field(default_factory=dict)  # sample -> Decoded, newer than held

    def receive(self, data: bytes) -> Decoded | None:
        """Check one datagram; the decoded one, or None when it was rejected (and counted)."""
        try:
            d = decode(data)
        except CodecError as exc:
            setattr(self, exc.kind, getattr(self, exc.kind) + 1)
            return None
        self.last_tick = max(self.last_tick, d.tick)
        if d.flags & LAST_OF_TICK:
            self.last_of_tick = max(self.last_of_tick, d.tick)
        if not d.flags & PAYLOAD:
            self.heartbeats += 1
            return d
        self.arrived.append(d.sample)
        if d.sample < self.newest_seen:
            self.reordered += 1
        self.newest_seen = max(self.newest_seen, d.sample)
        if d.sample <= self.held_sample or d.sample in self._pending:
            self.stale += 1
            return None
        self.accepted += 1
        self._pending[d.sample] = d
        return d

    def held(self, now: int | None = None) -> tuple:
        """The packet the site holds of the other at sample `now` (8 floats), as
        `telepass.sim.loop._held` forms it: the newest received, of a sample not after `now` (a
        site running late may have packets of the other's later samples: they wait); its
        energy increments summed with those of the packets it skipped; zero increments when
        nothing new arrived."""
        usable = [j for j in self._pending if now is None or j <= now]
        if not usable:
            if self.held_sample < 0:
                return self.initial
            row = self._held_row
            return (row[0], row[1], row[2], 0.0, 0.0, 0.0, row[6], row[7])
        index = max(usable)
        d = self._pending[index]
        row = d.payload
        previous = self.held_sample
        if index == previous + 1:
            packet = row
        else:
            dH = dK = dR = 0.0
            triples = self._increments(previous + 1, index)
            if triples is not None:
                for t in triples:
                    dH += t[0]
                    dK += t[1]
                    dR += t[2]
            else:
                self.approximated += 1
                before = self._held_sums
                dH, dK, dR = (d.sums[0] - before[0], d.sums[1] - before[1],
                              d.sums[2] - before[2])
            packet = (row[0], row[1], row[2], dH, dK, dR, row[6], row[7])
        self.held_sample, self._held_row, self._held_sums = index, row, d.sums
        self._pending = {j: e for j, e in self._pending.items() if j > index}
        return packet

    def _increments(self, first: int, last: int) -> list | None:
        """(dH, dK, dR) of samples first .. last from the pending datagrams, or None when one
        of them is in none (a gap longer than the windows)."""
        found = []
        for j in range(first, last + 1):
            for sample, d in self._pending.items():
                if sample == j:
                    found.append(d.payload[3:6])
                    break
                if 0 <= sample - 1 - j < len(d.window):
                    found.append(tuple(float(v) for v in d.window[sample - 1 - j]))
                    break
            else:
                return None
        return found

    def counters(self) -> dict[str, int]:
        return {"accepted": self.accepted, "heartbeats": self.heartbeats,
                "truncated": self.truncated, "bad_checksum": self.bad_checksum,
                "wrong_version": self.wrong_version, "stale": self.stale,
                "reordered": self.reordered, "approximated": self.approximated}


class Sender:
    """One site's outbound side: its recent packets (a ring of `history` samples: enough for
    the window and for a channel that holds packets back), their sums and windows."""

    def __init__(self, window: int = DEFAULT_WINDOW, from_master: bool = True,
                 history: int = 65_536):
        self.window = window
        self.from_master = from_master
        self.history = max(history, window + 1)
        self.seq = 0
        self.samples = 0
        self._payloads = np.zeros((self.history, 8))
        self._sums = np.zeros((self.history, 3))

    def record(self, sample: int, payload: tuple) -> None:
        """Book this site's packet of `sample` (samples come in order, 0, 1, 2, ...)."""
        if sample != self.samples:
            raise ValueError(f"sample {sample} out of order (expected {self.samples})")
        i = sample % self.history
        self._payloads[i] = payload
        before = self._sums[(sample - 1) % self.history] if sample else (0.0, 0.0, 0.0)
        s = self._sums[i]
        s[0] = before[0] + payload[3]  # in order, as the offline receiver adds them
        s[1] = before[1] + payload[4]
        s[2] = before[2] + payload[5]
        self.samples += 1

    def payload(self, sample: int) -> tuple:
        if not self.samples - self.history <= sample < self.samples:
            raise IndexError(f"sample {sample} is not in the sender's history")
        return tuple(self._payloads[sample % self.history].tolist())

    def datagram(self, sample: int | None, tick: int, last: bool = True) -> bytes:
        """The datagram of packet `sample` (None: a heartbeat), sent at `tick`."""
        flags = (LAST_OF_TICK if last else 0) | (FROM_MASTER if self.from_master else 0)
        if sample is None:
            seq, self.seq = self.seq, self.seq + 1
            return encode(flags, seq, tick)
        payload = self.payload(sample)
        lo, hi = max(sample - self.window, 0) % self.history, sample % self.history
        if lo <= hi:  # contiguous in the ring
            rows = self._payloads[lo:hi, 3:6][::-1]
        else:
            rows = self._payloads[np.arange(sample - 1, sample - self.window - 1, -1)
                                  % self.history, 3:6]
        window = rows.astype("<f8", copy=False).tobytes()
        seq, self.seq = self.seq, self.seq + 1
        return encode(flags | PAYLOAD, seq, tick, sample, payload,
                      tuple(self._sums[sample % self.history].tolist()), window)
