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

from collections import defaultdict

import numpy as np

from telepass.realtime.codec import DEFAULT_WINDOW
from telepass.realtime.devices import SimulatedDevice
from telepass.realtime.site import Limits, Site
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
             window: int = DEFAULT_WINDOW) -> tuple[dict[str, np.ndarray], dict]:
    """Step both sites over the scenario; (signals as `telepass.simulate` names them, info).

    info: the receivers' counters per site and the number of valid samples.
    """
    from telepass.sim.channel import tables

    limits = limits or Limits()
    master = Site.from_scenario(scenario, True, tdpc, limits, window)
    slave = Site.from_scenario(scenario, False, tdpc, limits, window)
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
        for data in forward.deliver(k):
            slave.receive(data)
        for data in backward.deliver(k):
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
    """The offline kernel over a recorded arrival pattern of len(received_f) samples."""
    from telepass.config.loading import load_scenario
    from telepass.config.presets import resolve
    from telepass.sim.loop import run_sites
    from telepass.sim.simulate import site_inputs

    n = len(received_f)
    rate = float(scenario.sample_rate)
    sc = load_scenario(scenario, {"duration": (n - 1) / rate}) if n - 1 != \
        scenario.n_samples else scenario
    inputs = list(site_inputs(sc, resolve(sc.tdpc, tdpc)))
    inputs[9] = np.ascontiguousarray(received_f, dtype=np.int64)
    inputs[10] = np.ascontiguousarray(received_b, dtype=np.int64)
    out = np.zeros((len(SIGNALS), n))
    n_valid = run_sites(*inputs, out)
    return {name: out[i, :n_valid].copy() for i, name in enumerate(SIGNALS)}
