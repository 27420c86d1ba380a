"""Two `run_site` processes, the master and the slave, at 1 kHz over UDP on 127.0.0.1.

Each process binds a UDP socket to a free port of 127.0.0.1, tells the parent its port, and
runs `telepass.realtime.live.run_site` with the scenario's simulated device against the other's
port: the loop `telepass site` runs on each machine, hello included (`telepass.realtime.hello`:
the two agree on sample 0 and on their session nonces; on one machine the measured clock
offset is close to 0). Each process records per sample its lateness, the packet of the other
site it held, and its forces. The recorded arrival pattern replayed through the offline kernel
(`telepass.realtime.rehearse.replay`) must give the same forces: `replay.max_abs_difference`.

Identity: the parent draws a fresh session key (`codec.new_key`) and gives it to both sites
over their setup pipes with the peer's port; each site takes datagrams only from the other's
address (others: `wrong_address`) and its receiver checks every datagram's HMAC tag,
direction, session nonce, sequence number, tick and sample window (`telepass.realtime.codec`).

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

import multiprocessing as mp
import os
import signal
import threading
import time
from dataclasses import replace
from multiprocessing.connection import wait

import numpy as np

from telepass.realtime.codec import REJECTIONS, new_key
from telepass.realtime.live import (
    Settings,
    SiteError,
    die_with_parent,
    open_socket,
    run_site,
    site_timing,
)

__all__ = ["LoopbackError", "Settings", "report", "run_loopback"]

HOST = "127.0.0.1"
STOP_S = 2.0  # s a site has to stop (each of join, terminate, kill)


class LoopbackError(RuntimeError):
    """The loopback run failed: a peer crashed or went silent, or a process did not start."""


def _site_process(scenario, master: bool, settings: Settings, conn, parent: int) -> None:
    """One site's process: handshake on `conn`, the loop, the record (or one line saying what
    went wrong) sent back on `conn`."""
    die_with_parent(parent, signal.SIGKILL)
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
    if not conn.poll(10.0):
        raise LoopbackError("no session key from the parent within 10 s")
    _, key = conn.recv()
    sock = open_socket((HOST, 0))
    try:
        conn.send(("ready", sock.getsockname()[1]))
        if not conn.poll(120.0):
            raise LoopbackError("no peer port from the parent within 120 s")
        _, peer_port = conn.recv()
        record = run_site(scenario, master, (HOST, peer_port), key, settings=settings,
                          sock=sock, stop=lambda: _stopped(conn),
                          on_start=lambda t0: conn.send(("started", t0)))
        for reason in ("peer_lost", "trip"):
            if record[reason]:
                raise LoopbackError(record[reason])
        return record
    except SiteError as exc:
        raise LoopbackError(str(exc)) from None
    finally:
        sock.close()


# s both sites may take to start on fresh sources: each compiles its step first (a 3-DOF
# site's took over 130 s on this 2-core machine under load, review of issue 24)
COMPILE_ALLOWANCE = 600.0


def run_loopback(scenario, settings: Settings | None = None, on_ready=None) -> dict:
    """Run both processes over the whole scenario; {"master": record, "slave": record,
    "interrupted": bool}. Raises LoopbackError when a process fails or goes silent.
    `on_ready(addresses)`: called once both have started (the hello done), with {"master":
    (host, port), "slave": ...}.
    SIGTERM is taken as Ctrl-C while this runs (in the main thread)."""
    settings = settings or Settings()
    if settings.hello_timeout == Settings.hello_timeout:  # both compile first: allow for it
        settings = replace(settings, hello_timeout=COMPILE_ALLOWANCE)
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
        _send(conns["master"], ("peer", ready["slave"][0]))
        _send(conns["slave"], ("peer", ready["master"][0]))
        _expect(conns, procs, "started", settings.hello_timeout + 10.0)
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


def _per_axis(scenario, series: dict) -> dict:
    """An n-DOF run's vector series (samples, 3) as columns: each along the paper wall's
    normal under its own name (n . q, as `telepass.sim.signals_nd` reports it: what the
    figures draw), then per axis (q_m_x, ...)."""
    from telepass.analysis.axes import wall_normal
    from telepass.sim.signals_nd import axis_name

    normal = wall_normal(scenario)
    out, axes = {}, {}
    for name, values in series.items():
        if values.ndim == 2:
            out[name] = values[:, :scenario.dof] @ normal
            axes.update({axis_name(name, i): values[:, i] for i in range(scenario.dof)})
        else:
            out[name] = values
    return {**out, **axes}


def report(scenario, settings: Settings, run: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """timing.json's content and the time series of both sites (with the replay)."""
    from telepass.realtime.rehearse import compare_replay, configured_channel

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
    found = compare_replay(scenario, settings.tdpc, received_f, received_b, series)
    if scenario.dof > 1:
        series = _per_axis(scenario, series)
    series.update({f"{name}_replay": values for name, values in found.pop("replayed").items()})
    forward, backward = _direction(m, s), _direction(s, m)
    packets = {key: forward[key] + backward[key] for key in forward}
    timing = {
        "scenario": scenario.name, "tdpc": settings.tdpc or scenario.tdpc.preset,
        "sample_rate_hz": float(scenario.sample_rate), "duration_s": scenario.duration,
        "samples": n, "interrupted": bool(run["interrupted"]),
        "realtime_scheduling": bool(m["realtime"] and s["realtime"]),
        "master": site_timing(m, period), "slave": site_timing(s, period),
        "packets": {**packets, "forward": forward, "backward": backward},
        "datagram_bytes": m["datagram_bytes"],
        "channel": configured_channel(scenario),
        "replay": found,
    }
    return timing, series
