"""The two sites, two simulated devices and an in-process channel, stepped sample by sample.

`rehearse(scenario, tdpc)` runs the real-time step API exactly as a hardware loop would, but
in one process and without a clock: the channel delivers each datagram (bytes) at the sample
the scenario's `[channel]` table says (`telepass.sim.channel.arrivals`; on the ideal channel, in
the same sample). It returns the same signals as `telepass.simulate`, and they are equal bit
for bit (tests/unit/test_realtime.py).

`replay(scenario, tdpc, received_f, received_b)` runs the offline kernel on a recorded arrival
pattern: `received_f[k]` is the master sample the slave held at sample k, `received_b[k]` the
slave sample the master held (-1: none yet), as a live run records them.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from telepass.realtime.codec import DEFAULT_WINDOW
from telepass.realtime.devices import SimulatedDevice
from telepass.realtime.site import Limits, site_pair
from telepass.sim.signals import SIGNALS

ROW = {name: i for i, name in enumerate(SIGNALS)}


class InProcessChannel:
    """Datagrams of one direction delivered at the sample of the arrival table (-1: lost)."""

    def __init__(self, arrival: np.ndarray | None):
        self.arrival = arrival  # None: the ideal channel (delivered in the same sample)
        self._due: dict[int, list[bytes]] = defaultdict(list)

    def send(self, sample: int, data: bytes | None) -> None:
        if data is None:
            return
        due = sample if self.arrival is None else int(self.arrival[sample])
        if due >= 0:
            self._due[due].append(data)

    def deliver(self, sample: int) -> list[bytes]:
        return self._due.pop(sample, [])


def rehearse(scenario, tdpc: str | None = None, limits: Limits | None = None,
             window: int = DEFAULT_WINDOW, inject=None, key: bytes | None = None
             ) -> tuple[dict[str, np.ndarray], dict]:
    """Step both sites over the scenario; (signals as `telepass.simulate` names them, info).

    info: the receivers' counters per site and the number of valid samples. `inject(k)`
    (tests): (datagrams to the master, to the slave) that arrive at sample k before the
    channel's, as a hostile or broken sender would put them there. `key`: the session key
    (None: a fresh one).
    """
    from telepass.sim.channel import tables

    master, slave = site_pair(scenario, tdpc, limits=limits or Limits(), window=window,
                              key=key)
    dev_m = SimulatedDevice.from_scenario(scenario, master=True)
    dev_s = SimulatedDevice.from_scenario(scenario, master=False)
    found = tables(scenario)
    forward = InProcessChannel(None if found is None else found[0].arrival)
    backward = InProcessChannel(None if found is None else found[1].arrival)
    n = scenario.n_samples + 1
    out = np.zeros((len(SIGNALS), n))
    n_valid = n
    for k in range(n):
        if dev_m.diverged() or dev_s.diverged():
            n_valid = k
            break
        wm, ws = dev_m.work, dev_s.work
        mm, ms = dev_m.read(), dev_s.read()
        forward.send(k, master.sense(mm))
        backward.send(k, slave.sense(ms))
        to_master, to_slave = inject(k) if inject is not None else ((), ())
        for data in (*to_slave, *forward.deliver(k)):
            slave.receive(data)
        for data in (*to_master, *backward.deliver(k)):
            master.receive(data)
        cm, cs = master.command(), slave.command()
        sm, ss = master.state, slave.state
        values = {"q_m": dev_m.position, "v_m": dev_m.velocity, "q_s": dev_s.position,
                  "v_s": dev_s.velocity, "F_h": mm.F, "F_e": ms.F, "F_m": cm.F, "F_s": cs.F,
                  "F_pas": cm.F_pas, "F_pas_s": cs.F_pas, "H": sm.H, "W_m": wm[0],
                  "W_h": wm[1], "W_s": ws[0], "W_e": ws[1]}
        for port, s in (("m", sm), ("s", ss)):
            for name in ("E_in", "E_out", "margin", "unpaid"):
                values[f"{name}_{port}"] = getattr(s, name)
            values[f"tank_{port}"], values[f"sent_{port}"] = s.tank, s.sent
            values[f"received_{port}"] = s.got
        values["spilled"], values["operator_energy"] = sm.spilled + ss.spilled, sm.drawn
        for name, value in values.items():
            out[ROW[name], k] = value
        if k < n - 1:
            dev_m.write(cm.force)
            dev_s.write(cs.force)
            dev_m.advance()
            dev_s.advance()
    signals = {name: out[i, :n_valid].copy() for i, name in enumerate(SIGNALS)}
    info = {"n_valid": n_valid, "master": master.receiver.counters(),
            "slave": slave.receiver.counters()}
    return signals, info


def replay(scenario, tdpc: str | None, received_f: np.ndarray, received_b: np.ndarray
           ) -> dict[str, np.ndarray]:
    """The offline kernel over a recorded arrival pattern of len(received_f) samples (at most
    the scenario's): every row of the run by name (dof > 1: the n-DOF kernel,
    `telepass.sim.nd.loop.run_sites_nd`, and the rows of `signals_nd.signal_names`). A shorter
    pattern (a run stopped early) is replayed over the whole scenario, holding its last
    packets, and cut: the kernel is causal, so its first samples are those of the short run
    (and no stiffness segment has to be left out)."""
    from telepass.config.presets import resolve

    options = resolve(scenario.tdpc, tdpc)
    if scenario.dof == 1:
        from telepass.sim.loop import run_sites
        from telepass.sim.simulate import site_inputs

        inputs, run, names = list(site_inputs(scenario, options)), run_sites, SIGNALS
    else:
        from telepass.sim.nd.build import site_inputs_nd
        from telepass.sim.nd.loop import run_sites_nd
        from telepass.sim.signals_nd import signal_names

        inputs, run = list(site_inputs_nd(scenario, options)), run_sites_nd
        names = signal_names(scenario.dof, options.energy == "per-axis")
    n, total = len(received_f), scenario.n_samples + 1
    if n > total:
        raise ValueError(f"{n} recorded samples, the scenario has {total}")
    for i, received in ((9, received_f), (10, received_b)):  # both kernels' argument order
        full = np.empty(total, dtype=np.int64)
        full[:n] = received
        full[n:] = received[-1] if n else -1
        inputs[i] = full
    out = np.zeros((len(names), total))
    n_valid = min(run(*inputs, out), n)
    return {name: out[i, :n_valid].copy() for i, name in enumerate(names)}


LIVE = ("F_m", "F_s", "F_pas", "F_pas_s")  # the forces a live run and its replay must share


def compare_replay(scenario, tdpc: str | None, received_f: np.ndarray, received_b: np.ndarray,
                   live: dict[str, np.ndarray]) -> dict:
    """The live forces of a run against the offline kernel over its recorded arrivals (dof > 1:
    `live`'s forces are (samples, 3) arrays, compared axis by axis):
    {max_abs_difference (N, the largest over forces and axes; inf when the replay diverged
    where the live run did not, nan with fewer than 2 samples), samples,
    arrivals_as_predicted (the scenario's own channel table), replayed: {name: array,
    nan-padded to the live length}}."""
    from telepass.sim.simulate import channel_tables

    n = len(received_f)
    difference = math.nan
    replayed = {}
    if n >= 2:
        offline = replay(scenario, tdpc, received_f, received_b)
        if scenario.dof == 1:
            pairs = {name: (live[name], name) for name in LIVE}
        else:  # each axis of each force; the rows along the wall normal too, for the figure
            from telepass.sim.signals_nd import axis_name

            pairs = {axis_name(name, i): (live[name][:, i], axis_name(name, i))
                     for name in LIVE for i in range(scenario.dof)}
        k = min(n, offline["F_m"].size)
        for name in (*LIVE, *pairs):
            replayed[name] = np.concatenate([offline[name][:k], np.full(n - k, np.nan)])
        difference = max(float(np.max(np.abs(values[:k] - offline[row][:k])))
                         for values, row in pairs.values()) if k else math.nan
        if k < n:
            difference = math.inf
    predicted_f, predicted_b = channel_tables(scenario)
    if predicted_f.size == 0:
        predicted_f = predicted_b = np.arange(scenario.n_samples + 1)
    as_predicted = bool(np.array_equal(received_f, predicted_f[:n])
                        and np.array_equal(received_b, predicted_b[:n]))
    return {"max_abs_difference": difference, "samples": n,
            "arrivals_as_predicted": as_predicted, "replayed": replayed}


def configured_channel(scenario) -> dict:
    """The scenario's channel as timing.json states it beside the measured delay."""
    out = {"ideal": bool(scenario.channel.ideal)}
    for name in ("forward", "backward"):
        d = scenario.channel.direction(name)
        out[name] = {"delay_s": float(d.delay), "jitter_s": float(d.jitter),
                     "loss": float(d.loss)}
    return out
