"""One site's real-time loop over UDP against its own monotonic clock: `run_site`.

`run_site(scenario, master, peer, key, ...)` is what `telepass site` runs on each machine and
what each of `telepass loopback`'s two processes runs: the hello (`telepass.realtime.hello`:
fingerprints, fresh nonces, sample 0), then per sample k

    deadline_k = t0 + k * period              (integers, ns: never accumulated floats)
    sleep to 200 us before it, then spin      (sleep-then-spin)
    read the device, sense                    (phase 1)
    send the datagrams due at this tick       (the scenario's [channel] injected here, at the
                                               sender: a packet is sent at the sample the
                                               channel table says it arrives, never if lost;
                                               the tick's last datagram is marked, a heartbeat
                                               when nothing is due)
    receive until the other site's last datagram of this tick has come, or until
    `exchange_budget` after the deadline      (so on the ideal channel each site commands with
                                               the other's packet of the same sample, as the
                                               offline kernel does)
    command, write the device, advance it     (phase 2)

Only datagrams from `peer` reach the receiver (the others are counted as `wrong_address`),
and it checks every one (`telepass.realtime.codec`: tag, direction, session, replay window,
tick and sample window, values).

Real-time scheduling (SCHED_FIFO priority 50, memory locked, a CPU of its own) is asked for
when permitted; the record says whether it was on.

The device (`telepass.realtime.devices.Device`) is opened before the hello and closed (after
a zero force) whatever happens. A device call that raises, a read or write that returns more
than `device_timeout` s after the sample's deadline, or a reading that is not finite trips
the site: zero force written, the loop ends, the record so far is kept and `trip` says why in
one line. Bounded waits: the hello (`hello_timeout`: `SiteError`), the other site's
silence (`peer_timeout`: the run ends, `peer_lost`), `stop()` polled every sample.
"""

from __future__ import annotations

import ctypes
import math
import os
import select
import socket
import time
from dataclasses import dataclass

import numpy as np

from telepass.realtime.codec import DEFAULT_WINDOW, new_nonce
from telepass.realtime.devices import SimulatedDevice, monotonic_ns
from telepass.realtime.site import Limits, Site

SPIN_NS = 200_000  # sleep to this much before a deadline, then spin
HOST = "127.0.0.1"
RECEIVE_BUFFER = 4 << 20  # bytes
_MCL_CURRENT, _MCL_FUTURE = 1, 2
_PR_SET_PDEATHSIG = 1


class SiteError(RuntimeError):
    """A site's run failed: the peer went silent, or the session did not start."""


@dataclass(frozen=True)
class Settings:
    tdpc: str | None = None
    realtime: bool = True  # ask for SCHED_FIFO + mlockall
    exchange_budget: float = 0.4  # of a period: the longest wait for the other's datagram
    peer_timeout: float = 1.0  # s of silence from the other process: it is lost
    # s, the sites' watchdog (None: the other way's delay + 4 jitter + 0.5 s)
    watchdog: float | None = None
    window: int = DEFAULT_WINDOW
    hello_timeout: float = 30.0  # s for the other site to answer the hello
    device_timeout: float = 0.1  # s after a deadline a device read or write may return
    fault: str | None = None  # tests: "slave-crash" / "slave-error" (an exception) mid-run

    def __post_init__(self):
        for name in ("exchange_budget", "peer_timeout", "hello_timeout", "device_timeout"):
            value = getattr(self, name)
            if not value > 0:  # NaN too
                raise ValueError(f"Settings.{name} must be positive, got {value!r}")
        if self.watchdog is not None:
            Limits(watchdog=self.watchdog)  # refuses NaN and non-positive values


def default_watchdog(scenario, master: bool) -> float:
    """The loop's watchdog [s]: the other way's delay + 4 jitter + 0.5 s."""
    d = scenario.channel.direction("backward" if master else "forward")
    return d.delay + 4.0 * d.jitter + 0.5


def sleep_until(deadline_ns: int, spin_ns: int = SPIN_NS) -> int:
    """Sleep to `spin_ns` before the deadline, then spin to it; the time woken (ns)."""
    remaining = deadline_ns - monotonic_ns() - spin_ns
    if remaining > 0:
        time.sleep(remaining / 1e9)
    now = monotonic_ns()
    while now < deadline_ns:
        now = monotonic_ns()
    return now


def realtime_scheduling(cpu: int | None) -> tuple[bool, str]:
    """Ask for SCHED_FIFO 50, locked memory and CPU `cpu`; (on, what happened)."""
    notes = []
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
    except (OSError, AttributeError) as exc:
        return False, f"SCHED_FIFO not permitted ({exc.__class__.__name__}: {exc})"
    notes.append("SCHED_FIFO 50")
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
        notes.append("memory locked")
    else:
        notes.append(f"mlockall failed ({os.strerror(ctypes.get_errno())})")
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {cpu})
            notes.append(f"CPU {cpu}")
        except OSError as exc:
            notes.append(f"CPU {cpu} refused ({exc.strerror or exc})")
    return True, ", ".join(notes)


def die_with_parent(parent: int, sig: int) -> None:
    """Ask the kernel to send `sig` to this process when its parent goes (Linux; elsewhere
    nothing); the parent gone already: exit."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, sig, 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux
    if os.getppid() != parent:
        os._exit(1)


def open_socket(bind: tuple[str, int]) -> socket.socket:
    """A non-blocking UDP socket bound to `bind` (port 0: a free one)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(bind)
        # room for a stalled loop's backlog (the kernel caps it at net.core.rmem_max)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return sock


def _arrival_table(scenario, master: bool) -> np.ndarray | None:
    from telepass.sim.channel import DIRECTIONS, arrivals

    if scenario.channel.ideal:
        return None
    stream = 0 if master else 1
    return arrivals(scenario.channel.direction(DIRECTIONS[stream]), scenario.n_samples + 1,
                    float(scenario.sample_rate), scenario.seed, stream).arrival


def _device_line(role: str, what: str, k: int) -> str:
    return f"the {role}'s device {what} at sample {k}: force set to zero, the run stopped"


def run_site(scenario, master: bool, peer: tuple[str, int], key: bytes, device=None,
             settings: Settings = Settings(), sock: socket.socket | None = None,
             bind: tuple[str, int] = (HOST, 0), stop=None, on_start=None) -> dict:
    """Run one site over the whole scenario against the site at `peer`; its record (arrays
    per sample, counters, the hello's figures, `trip`). `device`: a `Device` (None: the
    scenario's simulated one); `sock`: a bound socket (None: one bound to `bind`); `stop()`:
    polled every sample, true ends the run after it (`interrupted`); `on_start(t0)`: called
    once the session has started. Raises SiteError (one line) when the hello fails; a device
    that trips the safety layer (`trip`) or a peer silent for `peer_timeout` s (`peer_lost`)
    ends the run with the record so far, each reason in one line."""
    from telepass.realtime.hello import HelloError, fingerprint, handshake

    role = "master" if master else "slave"
    other = "slave" if master else "master"
    peer = (socket.gethostbyname(peer[0]), int(peer[1]))
    n = scenario.n_samples + 1
    period = round(1e9 / float(scenario.sample_rate))
    watchdog = settings.watchdog if settings.watchdog is not None else default_watchdog(
        scenario, master)
    site_class, device_class = _classes(scenario)
    site = site_class.from_scenario(scenario, master, settings.tdpc, Limits(watchdog=watchdog),
                                    settings.window, key)
    device = device if device is not None else device_class.from_scenario(scenario, master)
    arrival = _arrival_table(scenario, master)
    own = sock is None
    sock = open_socket(bind) if own else sock
    bound = "{}:{}".format(*sock.getsockname()[:2])
    opened = False
    try:
        # warm up the compiled functions on copies (not the run's site and device)
        warm = site_class.from_scenario(scenario, master, settings.tdpc)
        warm_dev = device_class.from_scenario(scenario, master=master)
        warm.sense(warm_dev.read())
        warm.command()
        warm_dev.write(warm.ZERO)
        warm_dev.advance()
        rt, rt_note = (realtime_scheduling(0 if master else 1 if (os.cpu_count() or 1) > 1
                                           else 0)
                       if settings.realtime else (False, "not asked for (--no-realtime)"))
        if hasattr(device, "open"):
            try:
                device.open()
            except Exception as exc:  # noqa: BLE001 - the adapter's error, in one line
                raise SiteError(f"the {role}'s device raised {type(exc).__name__} in open: "
                                f"{_first(exc)}") from None
        opened = True
        nonce = new_nonce()
        try:
            start = handshake(sock, peer, key, master, nonce, fingerprint(scenario,
                                                                            settings.tdpc),
                              site.receiver, settings.hello_timeout, stop)
        except HelloError as exc:
            raise SiteError(str(exc)) from None
        site.sender.session, site.receiver.session = nonce, start.peer_session
        if on_start is not None:
            on_start(start.t0_ns)
        record = _loop(site, device, sock, peer, arrival, n, period, start.t0_ns, settings,
                       master, stop)
    finally:
        if opened:
            _safe_close(device, site.ZERO)
        if own:
            sock.close()
    events = site.events
    rtt = np.frombuffer(site.receiver.round_trips, dtype=np.int64).copy()
    record.update({
        "realtime": rt, "scheduling": rt_note, "t0": start.t0_ns, "watchdog_s": watchdog,
        "receiver": site.receiver.counters(),
        "arrived": np.array(site.receiver.arrived, dtype=np.int64),
        "safety": {"watchdog": events.watchdog, "velocity": events.velocity,
                   "nonfinite": events.nonfinite, "force_limited": events.force_limited,
                   "first": dict(events.first)},
        "hello": {"offset_s": None if start.offset_ns is None else start.offset_ns / 1e9,
                  "round_trip_s": (None if start.round_trip_ns is None
                                   else start.round_trip_ns / 1e9),
                  "hellos_sent": start.hellos},
        "round_trips_ns": rtt, "peer": f"{peer[0]}:{peer[1]}",
        "bind": bound,
        "role": role, "other": other})
    return record


def _classes(scenario) -> tuple[type, type]:
    """(site, simulated device) of the scenario's dof (dof > 1: `telepass.realtime.site_nd`)."""
    if scenario.dof == 1:
        return Site, SimulatedDevice
    from telepass.realtime.devices_nd import SimulatedDeviceND
    from telepass.realtime.site_nd import SiteND

    return SiteND, SimulatedDeviceND


def _safe_close(device, zero=0.0) -> None:
    """Zero force (`zero`: 0.0, or a vector of zeros), then close: each step tried whatever
    the other did."""
    for call in (lambda: device.write(zero), getattr(device, "close", None)):
        if call is not None:
            try:
                call()
            except Exception:  # noqa: BLE001, S110 - the run's own error is the one to report
                pass


def _first(exc: Exception) -> str:
    return (str(exc).splitlines() or [""])[0][:200]


def _finite(m) -> bool:
    return all(math.isfinite(x) for x in (m.q, m.F, m.noise)) and not math.isinf(m.v)


def _finite_nd(m) -> bool:
    return all(map(math.isfinite, (*m.q, *m.F, *m.noise))) and not any(map(math.isinf, m.v))


def _loop(site, device, sock, peer, arrival, n, period, t0, settings, master, stop) -> dict:
    role = "master" if master else "slave"
    late = np.zeros(n, dtype=np.int64)
    busy = np.zeros(n, dtype=np.int64)  # ns from the deadline to the force written
    held = np.full(n, -1, dtype=np.int64)
    exchange_late = np.zeros(n, dtype=bool)
    each = (n, *np.shape(site.ZERO))  # per sample, a number or (n-DOF) a 3-vector
    finite = _finite if each == (n,) else _finite_nd
    F = np.zeros(each)
    F_pas = np.zeros(each)
    force = np.zeros(each)
    q = np.zeros(each)
    v = np.zeros(each)
    F_port = np.zeros(each)
    sent_tick = np.full(n, -1, dtype=np.int64)  # tick at which packet i was sent, -1: never
    sent_ns = np.zeros(n, dtype=np.int64)  # when its send returned
    due: dict[int, list[int]] = {}
    dropped = 0
    send_errors = recv_errors = 0  # socket errors: counted, the loop goes on
    budget = int(settings.exchange_budget * period)
    device_ns = int(settings.device_timeout * 1e9)
    timeout_ns = None if math.isinf(settings.peer_timeout) else int(settings.peer_timeout * 1e9)
    receiver = site.receiver
    buffer = bytearray(65_536)  # any datagram whole: an oversized one is seen at its size
    view = memoryview(buffer)
    last_heard = t0
    done = 0
    trip = peer_lost = None
    interrupted = False
    for k in range(n):
        if stop is not None and stop():
            interrupted = True
            break
        if settings.fault == "slave-crash" and not master and k == n // 2:
            os._exit(3)  # a crash: no goodbye, no result
        if settings.fault == "slave-error" and not master and k == n // 2:
            raise RuntimeError(f"a fault injected at sample {k}\nsecond line")
        deadline = t0 + k * period
        woke = sleep_until(deadline)
        late[k] = woke - deadline
        try:
            m = device.read()
        except Exception as exc:  # noqa: BLE001 - any adapter error trips the site
            trip = _device_line(role, f"raised {type(exc).__name__} in read: {_first(exc)}", k)
            break
        took = monotonic_ns() - woke
        if took > device_ns:
            trip = _device_line(role, f"read took {took / 1e9:.3g} s (limit "
                                      f"{settings.device_timeout:g} s)", k)
            break
        if not finite(m):
            trip = _device_line(role, f"returned a non-finite reading {tuple(m)}", k)
            break
        q[k], v[k], F_port[k] = m.q, m.v, m.F
        site.sense(m, send=False)
        if arrival is None:
            due.setdefault(k, []).append(k)
        elif arrival[k] < 0:
            dropped += 1
        else:
            due.setdefault(int(arrival[k]), []).append(k)
        samples = sorted(due.pop(k, []))
        try:
            if samples:
                for i, sample in enumerate(samples):
                    sock.sendto(site.sender.datagram(sample, k, i == len(samples) - 1), peer)
                    sent_tick[sample] = k
                    sent_ns[sample] = monotonic_ns()
            else:
                sock.sendto(site.sender.datagram(None, k), peer)
        except OSError:  # the peer's port is gone (it stopped): the silence below tells
            send_errors += 1
        end = deadline + budget
        while True:
            try:
                size, source = sock.recvfrom_into(buffer)
            except BlockingIOError:
                if receiver.last_of_tick >= k:
                    break
                now = monotonic_ns()
                if now >= end:
                    exchange_late[k] = True
                    break
                select.select([sock], [], [], (end - now) / 1e9)
                continue
            except OSError:
                recv_errors += 1
                continue
            if source[:2] != peer:
                receiver.reject("wrong_address")
                continue
            last_heard = monotonic_ns()
            site.receive(bytes(view[:size]))
        cmd = site.command()
        before = monotonic_ns()
        try:
            device.write(cmd.force)
        except Exception as exc:  # noqa: BLE001
            trip = _device_line(role, f"raised {type(exc).__name__} in write: {_first(exc)}", k)
            break
        busy[k] = monotonic_ns() - deadline
        held[k], F[k], F_pas[k], force[k] = cmd.held, cmd.F, cmd.F_pas, cmd.force
        done = k + 1
        took = monotonic_ns() - before
        if took > device_ns:
            trip = _device_line(role, f"write took {took / 1e9:.3g} s (limit "
                                      f"{settings.device_timeout:g} s)", k)
            break
        device.advance()
        if timeout_ns is not None and monotonic_ns() - last_heard > timeout_ns:
            peer_lost = (f"the {'slave' if master else 'master'} sent nothing for "
                         f"{settings.peer_timeout:g} s (at sample {k}): it crashed or stopped")
            break
    # what is in the socket now was sent before this instant (loopback's send delivers at
    # once): it counts as received; what the other sends later was in flight at the stop
    drained = monotonic_ns()
    while True:
        try:
            size, source = sock.recvfrom_into(buffer)
        except BlockingIOError:
            break
        except OSError:
            continue
        if source[:2] != peer:
            receiver.reject("wrong_address")
        else:
            site.receive(bytes(view[:size]))
    return {"done": done, "late": late[:done], "busy": busy[:done], "held": held[:done],
            "exchange_late": exchange_late[:done], "F": F[:done], "F_pas": F_pas[:done],
            "force": force[:done], "q": q[:done], "v": v[:done], "F_port": F_port[:done],
            "sent_tick": sent_tick, "sent_ns": sent_ns, "drained_ns": drained,
            "dropped_by_channel": dropped,
            "socket_errors": {"send": send_errors, "receive": recv_errors},
            "interrupted": interrupted, "trip": trip, "peer_lost": peer_lost,
            "datagram_bytes": site.sender.layout.size(site.sender.window)}


def percentile(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if values.size else math.nan


def site_timing(r: dict, period_s: float) -> dict:
    """One site's part of timing.json from its record."""
    late = r["late"] / 1e9
    busy = r["busy"] / 1e9
    done = r["done"]
    span = (done - 1) * period_s + (late[-1] - late[0]) if done > 1 else math.nan
    one_way = r["round_trips_ns"] / 2e9
    return {"samples": done, "p50_lateness_s": percentile(late, 50),
            "p99_lateness_s": percentile(late, 99),
            "max_lateness_s": float(late.max()) if done else math.nan,
            "deadline_misses": int(np.count_nonzero(busy > period_s)),
            "late_exchanges": int(np.count_nonzero(r["exchange_late"])),
            "p99_command_s": percentile(busy, 99),
            "achieved_rate_hz": (done - 1) / span if done > 1 and span > 0 else math.nan,
            "realtime_scheduling": bool(r["realtime"]), "scheduling": r["scheduling"],
            "watchdog_s": r["watchdog_s"], "safety": r["safety"], "receiver": r["receiver"],
            "socket_errors": r["socket_errors"],
            "one_way_delay_s": {"p50": percentile(one_way, 50), "p99": percentile(one_way, 99),
                                "min": float(one_way.min()) if one_way.size else math.nan,
                                "round_trips": int(one_way.size)},
            "hello": r["hello"], "trip": r["trip"], "peer_lost": r["peer_lost"]}
