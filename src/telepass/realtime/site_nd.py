"""An n-DOF site as a real-time loop runs it: `telepass.realtime.site.Site` on vectors.

    master, slave = site_pair_nd(scenario, tdpc="extended")   # dof = 2 or 3
    datagram = master.sense(MeasurementND(q, v, F))            # 3-tuples, the scenario's frame
    master.receive(data)
    cmd = master.command()                                      # cmd.force: 3 floats
    device.write(cmd.force)

The same order, watchdog and refusals as the 1-DOF `Site`, through the compiled n-DOF step
(`telepass.realtime.step_nd` on `telepass.sim.nd.sites`: no second implementation). Its
datagrams are version 4 with `dof` axes (`telepass.realtime.codec.layout_nd`; a dof = 2 site
sends x and y and holds z at 0), with the window cut to one Ethernet frame
(`codec.fitting_window`). The safety limits act on norms: `Limits.max_velocity` on |v|, and
`max_force` scales the force written towards 0 along its own direction (as the actuator's
`max_force_norm` does), so a limited force keeps its direction.
"""

from __future__ import annotations

import math

import numpy as np

from telepass.realtime.codec import (
    DEFAULT_WINDOW,
    Receiver,
    Sender,
    fitting_window,
    layout_nd,
    narrow,
    new_key,
    widen,
)
from telepass.realtime.devices_nd import ZERO3, MeasurementND
from telepass.realtime.site import LEAD_S, Limits, Site, largest_delay
from telepass.realtime.step_nd import (
    MEASUREMENT_FIELDS_ND,
    PACKET_FIELDS_ND,
    command_into_nd,
    sense_into_nd,
    state_of_nd,
)
from telepass.sim.nd import N_AXES
from telepass.sim.records import to_row

NO_LIMITS = Limits()


class SiteND(Site):
    """One n-DOF site: its parameters (`SiteParamsND`), state, sender, receiver, safety."""

    ZERO = ZERO3

    def __init__(self, params, state0, own_rest, other_rest, limits: Limits = NO_LIMITS,
                 window: int = DEFAULT_WINDOW, key: bytes | None = None, reach: int = 0,
                 history: int | None = None):
        """`state0`: the `SiteStateND` at rest; `own_rest`, `other_rest`: the `PacketND`s at
        rest of this site and of the other (`telepass.sim.nd.sites.at_rest_nd`)."""
        self.params = params
        self.master = bool(params.is_master)
        self.limits = limits
        self.key = new_key() if key is None else bytes(key)
        self.axes = int(params.dof)
        layout = layout_nd(self.axes)
        window = fitting_window(layout, window)
        self._row = to_row(params)
        self._state = to_row(state0)
        self.sender = Sender(self.key, window=window, from_master=self.master,
                             history=reach + window + 1 if history is None else history,
                             layout=layout)
        rate = float(params.sample_rate)
        self.receiver = Receiver(narrow(to_row(other_rest), self.axes), self.key,
                                 from_master=not self.master, reach=reach,
                                 lead=math.ceil(LEAD_S * rate), layout=layout)
        self._rest = narrow(to_row(own_rest), self.axes)
        self._meas = np.zeros(MEASUREMENT_FIELDS_ND)
        self._own = np.zeros(PACKET_FIELDS_ND)
        self._other = np.zeros(PACKET_FIELDS_ND)
        self._out = np.zeros(3 * N_AXES)
        self._start(rate)

    @classmethod
    def from_scenario(cls, scenario, master: bool, tdpc: str | None = None,
                      limits: Limits = NO_LIMITS, window: int = DEFAULT_WINDOW,
                      key: bytes | None = None) -> SiteND:
        from telepass.config.presets import resolve
        from telepass.sim.nd.build import site_inputs_nd

        inputs = site_inputs_nd(scenario, resolve(scenario.tdpc, tdpc))
        i, j = (0, 1) if master else (1, 0)
        return cls(inputs[i], inputs[2 + i], inputs[4 + i], inputs[4 + j], limits, window, key,
                   largest_delay(scenario))

    @property
    def state(self):
        """The `telepass.sim.nd.sites.SiteStateND` after the last command."""
        return state_of_nd(self._state)

    def _sensed_into(self, m: MeasurementND) -> bool:
        if not (all(map(math.isfinite, (*m.q, *m.F, *m.noise)))
                and (all(map(math.isfinite, m.v)) or not self.params.velocity_measured)):
            return False
        meas = self._meas
        meas[0:3], meas[6:9], meas[9:12] = m.q, m.F, m.noise
        meas[3:6] = [v if math.isfinite(v) else 0.0 for v in m.v]
        sense_into_nd(self._row, self._state, meas, self._own)
        return True

    def _sent(self) -> tuple:
        return narrow(self._own, self.axes)

    def _commanded(self, other: tuple) -> tuple:
        self._other[:] = widen(other, self.axes)
        command_into_nd(self._row, self._state, self._own, self._other, self._out)
        out = self._out.tolist()
        return tuple(out[0:3]), tuple(out[3:6]), tuple(out[6:9])

    def _speed(self) -> float:
        return math.sqrt(float(self._own[3:6] @ self._own[3:6]))

    @staticmethod
    def _finite(force) -> bool:
        return all(map(math.isfinite, force))

    def _bounded(self, force, k: int):
        size = math.sqrt(sum(f * f for f in force))
        limit = self.limits.max_force
        if size > limit:
            force = tuple(f * (limit / size) for f in force)
            self.events.add("force_limited", k)
        return force


def site_pair_nd(scenario, tdpc: str | None = None, **kwargs) -> tuple[SiteND, SiteND]:
    """The master and the slave site of a dof > 1 scenario sharing one fresh session key."""
    key = kwargs.pop("key", None) or new_key()
    return (SiteND.from_scenario(scenario, True, tdpc, key=key, **kwargs),
            SiteND.from_scenario(scenario, False, tdpc, key=key, **kwargs))
