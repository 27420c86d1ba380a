"""The two n-DOF sites, two simulated n-DOF devices and the in-process channel, per sample.

`rehearse_nd(scenario, tdpc)` is `telepass.realtime.rehearse.rehearse` for dof > 1: the real-
time step API (`telepass.realtime.site_nd`, datagrams as bytes through
`rehearse.InProcessChannel`) without a clock. It returns every vector signal per axis
(`telepass.sim.signals_nd.axis_names`: q_m_x, ..., F_pas_s_z) and the port energies the
offline kernel reports beside them (H, W_m, W_h, W_s, W_e), equal to `telepass.simulate`'s
bit for bit (tests/unit/nd/test_realtime_step.py).
`rehearse.replay` runs the offline n-DOF kernel on a recorded arrival pattern.
"""

from __future__ import annotations

import numpy as np

from telepass.realtime.codec import DEFAULT_WINDOW
from telepass.realtime.devices_nd import SimulatedDeviceND
from telepass.realtime.rehearse import InProcessChannel
from telepass.realtime.site import Limits
from telepass.realtime.site_nd import site_pair_nd
from telepass.sim.signals_nd import VECTOR, axis_name

ENERGIES = ("H", "W_m", "W_h", "W_s", "W_e")


def rehearse_nd(scenario, tdpc: str | None = None, limits: Limits | None = None,
                window: int = DEFAULT_WINDOW, inject=None, key: bytes | None = None
                ) -> tuple[dict[str, np.ndarray], dict]:
    """Step both n-DOF sites over the scenario; (signals by name, info) as `rehearse`."""
    from telepass.sim.channel import tables

    master, slave = site_pair_nd(scenario, tdpc, limits=limits or Limits(), window=window,
                                 key=key)
    dev_m = SimulatedDeviceND.from_scenario(scenario, master=True)
    dev_s = SimulatedDeviceND.from_scenario(scenario, master=False)
    found = tables(scenario)
    forward = InProcessChannel(None if found is None else found[0].arrival)
    backward = InProcessChannel(None if found is None else found[1].arrival)
    n, dof = scenario.n_samples + 1, scenario.dof
    names = [axis_name(v, i) for v in VECTOR for i in range(dof)] + list(ENERGIES)
    out = {name: np.zeros(n) for name in names}
    n_valid = n
    for k in range(n):
        if dev_m.diverged() or dev_s.diverged():
            n_valid = k
            break
        (W_m, W_h), (W_s, W_e) = dev_m.work, dev_s.work
        mm, ms = dev_m.read(), dev_s.read()
        forward.send(k, master.sense(mm))
        backward.send(k, slave.sense(ms))
        to_master, to_slave = inject(k) if inject is not None else ((), ())
        for data in (*to_slave, *forward.deliver(k)):
            slave.receive(data)
        for data in (*to_master, *backward.deliver(k)):
            master.receive(data)
        cm, cs = master.command(), slave.command()
        H = master.state.H
        vectors = {"q_m": dev_m.position, "q_s": dev_s.position, "v_m": dev_m.velocity,
                   "v_s": dev_s.velocity, "F_h": mm.F, "F_m": cm.F, "F_s": cs.F, "F_e": ms.F,
                   "F_pas": cm.F_pas, "F_pas_s": cs.F_pas}
        for name, u in vectors.items():
            for i in range(dof):
                out[axis_name(name, i)][k] = u[i]
        for name, value in zip(ENERGIES, (H[0] + H[1] + H[2], W_m, W_h, W_s, W_e), strict=True):
            out[name][k] = value
        if k < n - 1:
            dev_m.write(cm.force)
            dev_s.write(cs.force)
            dev_m.advance()
            dev_s.advance()
    signals = {name: values[:n_valid].copy() for name, values in out.items()}
    info = {"n_valid": n_valid, "master": master.receiver.counters(),
            "slave": slave.receiver.counters()}
    return signals, info
