"""The session start of two sites: a hello each way, fingerprints compared, fresh nonces, t0.

Each site sends a hello (`telepass.realtime.codec.encode_hello`: its session nonce, the
other's as it last saw it, its clock and the echo of the other's newest hello, the master's
sample 0, the fingerprint) every `RESEND_S` until the session starts.

Freshness: a site takes the other's nonce only from a hello that echoes its own current nonce,
so a hello recorded in an earlier session (valid tag, same key file) cannot start a session.
The master decides sample 0 (`START_DELAY_NS` after it knows the slave has its nonce) on its
clock; the slave converts it to its own with the clock offset of the hello with the shortest
round trip, theta = ((t2 - t1) + (t3 - t4)) / 2 (NTP's on-wire estimate, RFC 5905 section 8).
The fingerprints (`fingerprint`) must be equal item by item: otherwise each site refuses in one
line naming the items that differ, and sends its hello a few more times so the other one learns
it too.
"""

from __future__ import annotations

import hashlib
import json
import select
import time
from dataclasses import dataclass

from telepass.realtime.codec import (
    HELLO,
    PACKET_LAYOUT,
    CodecError,
    Receiver,
    decode_hello,
    encode_hello,
    layout_nd,
)

RESEND_S = 0.02  # s between hellos
START_DELAY_NS = 300_000_000  # from the master's decision to sample 0
REFUSAL_REPEATS = 3  # hellos sent after a refusal, so the other site sees the mismatch too
_PLAIN = ("duration", "sample_rate", "seed")  # scenario items shown by value, not by digest


class HelloError(RuntimeError):
    """The session did not start: refused (fingerprints differ) or no answer in time."""


def _digest(value) -> str:
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()[:12]


def fingerprint(scenario, tdpc: str | None = None) -> dict[str, str]:
    """What both sites must share: telepass's version, the packet layout, the controller, the
    TDPC preset (resolved options) and each item of the scenario (its name and description
    aside), as short strings."""
    from telepass._version import __version__
    from telepass.config.presets import resolve
    from telepass.io.provenance import document

    doc = document(scenario)
    options = resolve(scenario.tdpc, tdpc)
    packet = ",".join(PACKET_LAYOUT)
    if scenario.dof > 1:  # version 4 datagrams of dof axes (`codec.layout_nd`)
        layout = layout_nd(scenario.dof)
        packet = f"version {layout.version}, {layout.axes} axes: {','.join(layout.fields)}"
    info = {"telepass": __version__, "packet": packet,
            "controller": f"{scenario.controller.type} {_digest(doc['controller'])}",
            "preset": f"{options.label} {_digest(repr(options))}"}
    for name, value in doc.items():
        if name in ("name", "description", "controller", "tdpc"):
            continue
        info[f"scenario.{name}"] = json.dumps(value) if name in _PLAIN else _digest(value)
    return info


def differences(here: dict, there: dict) -> list[str]:
    """The items of two fingerprints that differ, each with both values when short."""
    out = []
    for name in sorted(set(here) | set(there)):
        a, b = here.get(name, "(none)"), there.get(name, "(none)")
        if a != b:
            shown = (f" (here {a}, there {b})" if not (a + b).count("sha256:") or
                     name in ("controller", "preset") else "")
            out.append(name + shown)
    return out


def _send(sock, data: bytes, peer: tuple) -> None:
    try:
        sock.sendto(data, peer)
    except OSError:  # no route yet, a firewall: the next hello tries again, the timeout bounds it
        pass


@dataclass
class Start:
    """What the hello settled: the other's nonce, sample 0 on this site's clock, the clocks."""

    peer_session: int
    t0_ns: int
    offset_ns: int | None  # the other's clock minus this one's (None: no round trip measured)
    round_trip_ns: int | None  # the shortest hello round trip
    hellos: int  # hellos sent


def handshake(sock, peer: tuple, key: bytes, master: bool, session: int, info: dict,
              receiver: Receiver, timeout: float, stop=None, clock=time.monotonic_ns,
              role_names=("master", "slave")) -> Start:
    """Run the hello on the bound UDP socket `sock` with the site at `peer` (an (ip, port));
    datagrams from elsewhere and bad ones are counted on `receiver`. Raises HelloError (one
    line) on a refusal or when no session starts within `timeout` s; `stop()` true: give up."""
    me, other = role_names if master else role_names[::-1]
    buffer = bytearray(65_536)
    deadline = clock() + int(timeout * 1e9)
    peer_session = 0  # tentative until a hello echoes ours
    confirmed = 0
    echo = (0, 0)
    best: tuple[int, int] | None = None  # (round trip, offset)
    start_ns = 0  # master: sample 0 on its clock; slave: the master's, as received
    t0 = None
    seq = 0
    refused = None
    next_send = clock()
    tag_failures = same_role = 0
    while True:
        now = clock()
        if now >= next_send:
            _send(sock, encode_hello(key, master, session, seq, echo, peer_session, start_ns,
                                     info, clock), peer)
            seq += 1
            next_send = now + int(RESEND_S * 1e9)
            if refused is not None and seq >= refused[0]:
                raise HelloError(refused[1])
            if master and t0 is not None and now >= t0 - 2 * int(RESEND_S * 1e9):
                break  # the slave had hellos with the start for START_DELAY_NS
        if refused is None and now >= deadline:
            hint = (f"; {tag_failures} datagram(s) from it failed the tag: is --key the same "
                    "file on both sites?" if tag_failures else "")
            hint += (f"; it sent {same_role} hello(s) as the {me} too: one site must be the "
                     f"{other}" if same_role else "")
            raise HelloError(f"no session with the {other} at {peer[0]}:{peer[1]} within "
                             f"{timeout:g} s (no hello answered{hint})")
        if stop is not None and stop():
            raise HelloError(f"stopped before the session with the {other} started")
        ready, _, _ = select.select([sock], [], [], max(0.0, (next_send - clock()) / 1e9))
        if not ready:
            continue
        try:
            n, source = sock.recvfrom_into(buffer)
        except OSError:
            continue
        arrived = clock()
        if source[:2] != peer:
            receiver.reject("wrong_address")
            continue
        data = bytes(buffer[:n])
        if not (n > 3 and data[3] & HELLO):
            receiver.receive(data)  # a datagram of the run, sent early: counted, not used
            continue
        try:
            h = decode_hello(data, key)
        except CodecError as exc:
            receiver.reject(exc.kind)
            tag_failures += exc.kind == "bad_tag"
            continue
        if h.master == master:
            receiver.reject("wrong_direction")
            same_role += 1
            continue
        receiver.hellos += 1
        if refused is not None:
            continue
        diff = differences(info, h.info)
        if diff:
            refused = (seq + REFUSAL_REPEATS,
                       f"the {other} at {peer[0]}:{peer[1]} runs another session: "
                       + "; ".join(diff) + " (refused)")
            next_send = arrived
            continue
        if not confirmed:
            peer_session = h.session
        echo = (h.sent_ns, arrived)
        if h.echo_session != session:
            continue  # not (yet) an answer to this session's hellos
        confirmed, peer_session = 1, h.session
        if h.echo_ns:
            rtt = arrived - h.echo_ns - h.echo_hold_ns
            offset = ((h.sent_ns - h.echo_hold_ns - h.echo_ns) + (h.sent_ns - arrived)) // 2
            if best is None or rtt < best[0]:
                best = (rtt, offset)
        if master and t0 is None:
            t0 = start_ns = arrived + START_DELAY_NS
            next_send = arrived
        elif not master and h.start_ns:
            start_ns = h.start_ns
            t0 = h.start_ns - (best[1] if best is not None else 0)
            _send(sock, encode_hello(key, master, session, seq, echo, peer_session, start_ns,
                                     info, clock), peer)
            seq += 1
            break
    return Start(peer_session, t0, None if best is None else best[1],
                 None if best is None else best[0], seq)
