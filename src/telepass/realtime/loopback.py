"""Two processes, the master site and the slave site, at 1 kHz over UDP on 127.0.0.1.

Each process owns one site (`telepass.realtime.site`) and its simulated device
(`telepass.realtime.devices.SimulatedDevice`), binds a UDP socket to a free port of
127.0.0.1, and runs the loop of a hardware site against the system-wide monotonic clock:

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

Real-time scheduling (SCHED_FIFO priority 50, memory locked, one CPU per site) is asked for
when permitted; `timing.json` says whether it was on. Each process records per sample its
lateness, the packet of the other site it held, and its forces. The recorded arrival pattern
replayed through the offline kernel (`telepass.realtime.rehearse.replay`) must give the same
forces: `replay.max_abs_difference`.

Identity: the parent draws a fresh session key (`codec.new_key`) and gives it to both sites
over their setup pipes with the peer's port; each site `connect()`s its socket to the peer's
address (the kernel drops datagrams from any other) and its receiver checks every datagram's
HMAC tag, direction, tick and sample window (`telepass.realtime.codec`).

Lifetimes: a peer that sends nothing for `peer_timeout` seconds (heartbeats come every sample;
math.inf: never) ends the run with `LoopbackError`; Ctrl-C or SIGTERM to the parent stops both
processes after their current sample (a "stop" on their pipe). A site stops by itself when its
parent goes: on Linux the kernel kills it (`PR_SET_PDEATHSIG`, SIGKILL, set when it starts;
the signal follows the thread that started it, the one calling `run_loopback`), and
everywhere it stops at the first sample after its pipe reads end-of-file. A site that does not
stop within `STOP_S` seconds is terminated, then killed. No synchronisation primitive is used
(the pipes carry everything), so multiprocessing's resource tracker only holds the pipe it
reads and exits when the parent and both sites are gone. Any exception in a site reaches the
parent as one line (`LoopbackError`).
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing as mp
import os
import select
import signal
import socket
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import wait

import numpy as np

from telepass.realtime.codec import DEFAULT_WINDOW, REJECTIONS, datagram_bytes, new_key
from telepass.realtime.devices import SimulatedDevice, monotonic_ns
from telepass.realtime.site import Limits, Site

SPIN_NS = 200_000  # sleep to this much before a deadline, then spin
HOST = "127.0.0.1"
START_DELAY_NS = 300_000_000  # from the go to sample 0: both loops are waiting by then
RECEIVE_BUFFER = 4 << 20  # bytes
STOP_S = 2.0  # s a site has to stop (each of join, terminate, kill)
_MCL_CURRENT, _MCL_FUTURE = 1, 2
_PR_SET_PDEATHSIG = 1


class LoopbackError(RuntimeError):
    """The loopback run failed: a peer crashed or went silent, or a process did not start."""


@dataclass(frozen=True)
class Settings:
    tdpc: str | None = None
    realtime: bool = True  # ask for SCHED_FIFO + mlockall
    exchange_budget: float = 0.4  # of a period: the longest wait for the other's datagram
    peer_timeout: float = 1.0  # s of silence from the other process: it is lost
    # s, the sites' watchdog (None: the other way's delay + 4 jitter + 0.5 s)
    watchdog: float | None = None
    window: int = DEFAULT_WINDOW
    fault: str | None = None  # tests: "slave-crash" / "slave-error" (an exception) mid-run

    def __post_init__(self):
        for name in ("exchange_budget", "peer_timeout"):
            value = getattr(self, name)
            if not value > 0:  # NaN too
                raise ValueError(f"Settings.{name} must be positive, got {value!r}")
        if self.watchdog is not None:
            Limits(watchdog=self.watchdog)  # refuses NaN and non-positive values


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


def _die_with_parent(parent: int) -> None:
    """Ask the kernel to kill this process when its parent goes (Linux); gone already: exit."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux: the end-of-file on the pipe stops the loop
    if os.getppid() != parent:
        os._exit(1)


def _site_process(scenario, master: bool, settings: Settings, conn, parent: int) -> None:
    """One site's process: handshake on `conn`, the loop, the record (or one line saying what
    went wrong) sent back on `conn`."""
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops us through the pipe
    role = "master" if master else "slave"
    try:
        message = ("result", _site_loop(scenario, master, settings, conn))
    except LoopbackError as exc:
        message = ("error", str(exc))
    except Exception as exc:  # noqa: BLE001 - one line to the user, whatever it was
        text = (str(exc).splitlines() or [""])[0][:300]
        message = ("error", f"the {role} process failed: {type(exc).__name__}: {text}")
    try:
        conn.send(message)
    except OSError:
        pass  # the parent is gone: nobody to tell


def _arrival_table(scenario, master: bool) -> np.ndarray | None:
    from telepass.sim.channel import DIRECTIONS, arrivals

    if scenario.channel.ideal:
        return None
    stream = 0 if master else 1
    return arrivals(scenario.channel.direction(DIRECTIONS[stream]), scenario.n_samples + 1,
                    float(scenario.sample_rate), scenario.seed, stream).arrival


def _stopped(conn) -> bool:
    """A "stop" from the parent, or its end of the pipe closed (it is gone)."""
    if not conn.poll():
        return False
    try:
        conn.recv()
    except (EOFError, OSError):
        raise LoopbackError("the parent process is gone") from None
    return True


def _site_loop(scenario, master: bool, settings: Settings, conn) -> dict:
    n = scenario.n_samples + 1
    period = round(1e9 / float(scenario.sample_rate))
    watchdog = settings.watchdog
    if watchdog is None:
        d = scenario.channel.direction("backward" if master else "forward")
        watchdog = d.delay + 4.0 * d.jitter + 0.5
    if not conn.poll(10.0):
        raise LoopbackError("no session key from the parent within 10 s")
    _, key = conn.recv()
    site = Site.from_scenario(scenario, master, settings.tdpc, Limits(watchdog=watchdog),
                              settings.window, key)
    device = SimulatedDevice.from_scenario(scenario, master=master)
    arrival = _arrival_table(scenario, master)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((HOST, 0))
    # room for a stalled loop's backlog (the kernel caps it at net.core.rmem_max)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
    sock.setblocking(False)
    size = datagram_bytes(settings.window) + 64
    # warm up the compiled functions on copies (not the run's site and device)
    warm = Site.from_scenario(scenario, master, settings.tdpc)
    warm_dev = SimulatedDevice.from_scenario(scenario, master=master)
    warm.sense(warm_dev.read())
    warm.command()
    warm_dev.write(0.0)
    warm_dev.advance()
    rt, rt_note = (realtime_scheduling(0 if master else 1 if (os.cpu_count() or 1) > 1 else 0)
                   if settings.realtime else (False, "not asked for (--no-realtime)"))
    conn.send(("ready", sock.getsockname()[1], rt, rt_note))
    if not conn.poll(10.0):
        raise LoopbackError("no start from the parent within 10 s")
    _, peer_port, t0 = conn.recv()
    sock.connect((HOST, peer_port))  # from now on the kernel drops anyone else's datagrams

    late = np.zeros(n, dtype=np.int64)
    busy = np.zeros(n, dtype=np.int64)  # ns from the deadline to the force written
    held = np.full(n, -1, dtype=np.int64)
    exchange_late = np.zeros(n, dtype=bool)
    F = np.zeros(n)
    F_pas = np.zeros(n)
    force = np.zeros(n)
    q = np.zeros(n)
    v = np.zeros(n)
    F_port = np.zeros(n)
    sent_tick = np.full(n, -1, dtype=np.int64)  # tick at which packet i was sent, -1: never
    sent_ns = np.zeros(n, dtype=np.int64)  # when its send returned
    due: dict[int, list[int]] = {}
    dropped = 0
    send_errors = recv_errors = 0  # socket errors: counted, the loop goes on
    budget = int(settings.exchange_budget * period)
    timeout_ns = None if math.isinf(settings.peer_timeout) else int(settings.peer_timeout * 1e9)
    receiver = site.receiver
    last_heard = t0
    done = 0
    for k in range(n):
        if _stopped(conn):
            break
        if settings.fault == "slave-crash" and not master and k == n // 2:
            os._exit(3)  # a crash: no goodbye, no result
        if settings.fault == "slave-error" and not master and k == n // 2:
            raise RuntimeError(f"a fault injected at sample {k}\nsecond line")
        deadline = t0 + k * period
        woke = sleep_until(deadline)
        late[k] = woke - deadline
        m = device.read()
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
                    sock.send(site.sender.datagram(sample, k, i == len(samples) - 1))
                    sent_tick[sample] = k
                    sent_ns[sample] = monotonic_ns()
            else:
                sock.send(site.sender.datagram(None, k))
        except OSError:  # the peer's port is gone (it stopped): the silence below tells
            send_errors += 1
        end = deadline + budget
        while True:
            try:
                data = sock.recv(size)
            except BlockingIOError:
                if receiver.last_of_tick >= k:
                    break
                now = monotonic_ns()
                if now >= end:
                    exchange_late[k] = True
                    break
                select.select([sock], [], [], (end - now) / 1e9)
                continue
            except OSError:  # e.g. the peer's port refused an earlier datagram (ICMP)
                recv_errors += 1
                continue
            last_heard = monotonic_ns()
            site.receive(data)
        cmd = site.command()
        device.write(cmd.force)
        busy[k] = monotonic_ns() - deadline
        device.advance()
        held[k], F[k], F_pas[k], force[k] = cmd.held, cmd.F, cmd.F_pas, cmd.force
        done = k + 1
        if timeout_ns is not None and monotonic_ns() - last_heard > timeout_ns:
            raise LoopbackError(f"the {'slave' if master else 'master'} process sent nothing for "
                                f"{settings.peer_timeout:g} s (at sample {k}): it crashed or "
                                "stopped")
    # what is in the socket now was sent before this instant (loopback's send delivers at
    # once): it counts as received; what the other sends later was in flight at the stop
    drained = monotonic_ns()
    while True:
        try:
            site.receive(sock.recv(size))
        except BlockingIOError:
            break
        except OSError:
            continue
    sock.close()
    events = site.events
    return {"done": done, "late": late[:done], "busy": busy[:done], "held": held[:done],
            "exchange_late": exchange_late[:done], "F": F[:done], "F_pas": F_pas[:done],
            "force": force[:done], "q": q[:done], "v": v[:done], "F_port": F_port[:done],
            "sent_tick": sent_tick, "sent_ns": sent_ns, "drained_ns": drained,
            "arrived": np.array(receiver.arrived, dtype=np.int64),
            "dropped_by_channel": dropped, "receiver": receiver.counters(),
            "socket_errors": {"send": send_errors, "receive": recv_errors},
            "realtime": rt, "scheduling": rt_note, "t0": t0,
            "safety": {"watchdog": events.watchdog, "velocity": events.velocity,
                       "nonfinite": events.nonfinite, "force_limited": events.force_limited,
                       "first": dict(events.first)},
            "watchdog_s": watchdog}


def run_loopback(scenario, settings: Settings = Settings(), on_ready=None) -> dict:
    """Run both processes over the whole scenario; {"master": record, "slave": record,
    "interrupted": bool}. Raises LoopbackError when a process fails or goes silent.
    `on_ready(addresses)`: called once both run, with {"master": (host, port), "slave": ...}.
    SIGTERM is taken as Ctrl-C while this runs (in the main thread)."""
    ctx = mp.get_context("spawn")
    conns, procs = {}, {}
    for role in ("master", "slave"):
        parent, child = ctx.Pipe()
        conns[role] = parent
        procs[role] = ctx.Process(target=_site_process, name=f"telepass-{role}",
                                  args=(scenario, role == "master", settings, child,
                                        os.getpid()), daemon=True)
    interrupted = False
    main = threading.current_thread() is threading.main_thread()
    term = signal.signal(signal.SIGTERM, _interrupt) if main else None
    try:
        ignore = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None  # inherited:
        try:  # a Ctrl-C while the children start does not kill them; we stop them
            for p in procs.values():
                p.start()
        finally:
            if main:
                signal.signal(signal.SIGINT, ignore)
        key = new_key()
        for role in procs:
            _send(conns[role], ("key", key))
        ready = _expect(conns, procs, "ready", 120.0)
        t0 = monotonic_ns() + START_DELAY_NS
        _send(conns["master"], ("go", ready["slave"][0], t0))
        _send(conns["slave"], ("go", ready["master"][0], t0))
        if on_ready is not None:
            on_ready({role: (HOST, ready[role][0]) for role in procs})
        limit = scenario.duration + 30.0
        records: dict = {}
        try:
            _expect(conns, procs, "result", limit, records)
        except KeyboardInterrupt:
            interrupted = True
            for role in procs:
                _send(conns[role], ("stop",))
            _expect(conns, procs, "result", 10.0, records)
    finally:
        if main:
            signal.signal(signal.SIGTERM, term)
        for role in procs:
            _send(conns[role], ("stop",))
        _reap(procs.values())
        for c in conns.values():
            c.close()
    for role in procs:
        records[role] = dict(records[role][0], ready=ready[role])
    return {**records, "interrupted": interrupted}


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _send(conn, message) -> None:
    try:
        conn.send(message)
    except OSError:
        pass  # that process is gone: `_expect` says so


def _reap(procs) -> None:
    """Each process joined within STOP_S, else terminated, else killed (a stopped one too)."""
    for p in procs:
        if p.pid is None:
            continue  # never started
        for end in (None, p.terminate, p.kill):
            if end is not None:
                end()
            p.join(STOP_S)
            if not p.is_alive():
                break


def _expect(conns: dict, procs: dict, kind: str, timeout: float, got: dict | None = None
            ) -> dict:
    """The next message of `kind` from each site process (its other fields), by role; the
    first error any of them reports (or its death, or silence for `timeout` s) raises."""
    got = {} if got is None else got
    end = time.monotonic() + timeout
    while len(got) < len(procs):
        waiting = [role for role in procs if role not in got]
        remaining = end - time.monotonic()
        if remaining <= 0:
            _failed(procs[waiting[0]], kind, timeout)
        ready = wait([conns[role] for role in waiting], min(0.05, remaining))
        for role in waiting:
            if conns[role] in ready:
                try:
                    message = conns[role].recv()
                except (EOFError, OSError):
                    procs[role].join(STOP_S)
                    _failed(procs[role], kind, timeout)
                if message[0] == "error":
                    raise LoopbackError(message[1])
                if message[0] == kind:
                    got[role] = message[1:]
            elif not procs[role].is_alive() and not conns[role].poll():
                _failed(procs[role], kind, timeout)
    return got


def _failed(proc, kind: str, timeout: float):
    code = proc.exitcode
    raise LoopbackError(f"the {proc.name.removeprefix('telepass-')} process "
                        + (f"exited with code {code}" if code is not None else
                           f"did not answer within {timeout:g} s") + f" (waiting for {kind})")


def percentile(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if values.size else math.nan


def _site_timing(r: dict, period_s: float, n: int) -> dict:
    late = r["late"] / 1e9
    busy = r["busy"] / 1e9
    done = r["done"]
    span = (done - 1) * period_s + (late[-1] - late[0]) if done > 1 else math.nan
    return {"samples": done, "p50_lateness_s": percentile(late, 50),
            "p99_lateness_s": percentile(late, 99),
            "max_lateness_s": float(late.max()) if done else math.nan,
            "deadline_misses": int(np.count_nonzero(busy > period_s)),
            "late_exchanges": int(np.count_nonzero(r["exchange_late"])),
            "p99_command_s": percentile(busy, 99),
            "achieved_rate_hz": (done - 1) / span if done > 1 and span > 0 else math.nan,
            "realtime_scheduling": bool(r["realtime"]), "scheduling": r["scheduling"],
            "watchdog_s": r["watchdog_s"], "safety": r["safety"], "receiver": r["receiver"],
            "socket_errors": r["socket_errors"]}


def _direction(sender: dict, receiver: dict) -> dict:
    sent = np.flatnonzero(sender["sent_tick"] >= 0)
    arrived = np.unique(receiver["arrived"])
    in_time = sent[sender["sent_ns"][sent] < receiver["drained_ns"]]  # not in flight at the end
    lost = int(np.setdiff1d(in_time, arrived).size)
    return {"sent": int(sent.size), "received": int(arrived.size), "lost": lost,
            "dropped_by_channel": int(sender["dropped_by_channel"]),
            "reordered": int(receiver["receiver"]["reordered"]),
            "stale": int(receiver["receiver"]["stale"]),
            "rejected": int(sum(receiver["receiver"][k] for k in REJECTIONS if k != "stale"))}


def report(scenario, settings: Settings, run: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """timing.json's content and the time series of both sites (with the replay)."""
    from telepass.realtime.rehearse import replay
    from telepass.sim.simulate import channel_tables

    m, s = run["master"], run["slave"]
    period = 1.0 / float(scenario.sample_rate)
    n = min(m["done"], s["done"])
    received_f, received_b = s["held"][:n], m["held"][:n]
    series = {"t": np.arange(n) * period,
              "lateness_m": m["late"][:n] / 1e9, "lateness_s": s["late"][:n] / 1e9,
              "held_m": received_b, "held_s": received_f,
              "q_m": m["q"][:n], "q_s": s["q"][:n], "F_h": m["F_port"][:n],
              "F_e": s["F_port"][:n], "F_m": m["F"][:n], "F_s": s["F"][:n],
              "F_pas": m["F_pas"][:n], "F_pas_s": s["F_pas"][:n],
              "force_m": m["force"][:n], "force_s": s["force"][:n]}
    difference = math.nan
    if n >= 2:
        replayed = replay(scenario, settings.tdpc, received_f, received_b)
        k = min(n, replayed["F_m"].size)
        for name in ("F_m", "F_s", "F_pas", "F_pas_s"):
            series[f"{name}_replay"] = np.concatenate([replayed[name][:k],
                                                       np.full(n - k, np.nan)])
        difference = max(float(np.max(np.abs(series[name][:k] - replayed[name][:k])))
                         for name in ("F_m", "F_s", "F_pas", "F_pas_s")) if k else math.nan
        if k < n:
            difference = math.inf  # the replay diverged where the live run did not
    predicted_f, predicted_b = channel_tables(scenario)
    if predicted_f.size == 0:
        predicted_f = predicted_b = np.arange(scenario.n_samples + 1)
    as_predicted = bool(np.array_equal(received_f, predicted_f[:n])
                        and np.array_equal(received_b, predicted_b[:n]))
    forward, backward = _direction(m, s), _direction(s, m)
    packets = {key: forward[key] + backward[key] for key in forward}
    timing = {
        "scenario": scenario.name, "tdpc": settings.tdpc or scenario.tdpc.preset,
        "sample_rate_hz": float(scenario.sample_rate), "duration_s": scenario.duration,
        "samples": n, "interrupted": bool(run["interrupted"]),
        "realtime_scheduling": bool(m["realtime"] and s["realtime"]),
        "master": _site_timing(m, period, n), "slave": _site_timing(s, period, n),
        "packets": {**packets, "forward": forward, "backward": backward},
        "datagram_bytes": datagram_bytes(settings.window),
        "replay": {"max_abs_difference": difference, "samples": n,
                   "arrivals_as_predicted": as_predicted},
    }
    return timing, series
