"""A site of the chain as a real-time loop runs it: one `step` per sample, packets as bytes.

    master, slave = site_pair(scenario, tdpc="extended")   # one session key for both
    site = master                                          # (or MasterSite(..., key=key))
    m = device.read()
    datagram = site.sense(m)          # phase 1: this sample's packet, bytes for the other site
    site.receive(data)                # every datagram the other site sent that has arrived
    cmd = site.command()              # phase 2: the force to hold over the next period
    device.write(cmd.force)

`sense` and `command` call `telepass.sim.sites.sense` / `command`, the compiled functions the
offline kernel composes (through `telepass.realtime.step`): there is no second implementation
of the controller or of the TDPC. On the ideal channel both sites sense, exchange, then command
(each sees the other's packet of the same sample); over a delayed channel `step` does the three
in one call.

Safety (`Limits`): a watchdog (no new packet from the other site for `watchdog` seconds: zero
force, reported), a force limit and a velocity limit per device, and a measurement that is not
finite never reaches the actuator (the sample is refused, counted, and the force is zero). The
defaults are off, as the offline kernel runs; a hardware user sets them.

Identity: every datagram is tagged with a session key (`telepass.realtime.codec`). A site made
without `key=` draws a random one, so two sites made separately do not accept each other's
datagrams; `site_pair` makes the two sites of a scenario sharing one.

Order: per sample `sense`, then any `receive`, then `command`; a call out of that order raises
`StepOrderError` (a `command` without its `sense` would compute from zeros).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from telepass.realtime.codec import DEFAULT_WINDOW, Receiver, Sender, new_key, no_energy
from telepass.realtime.devices import Measurement
from telepass.realtime.step import PACKET_FIELDS, command_into, sense_into, state_of, state_row
from telepass.sim.sites import (
    SiteParams,
    at_rest,
    initial_state,
    quantise,
    site_parameters,
    site_row,
)

LEAD_S = 1.0  # s the other site's clock may run ahead or behind (datagrams beyond: dropped)


@dataclass(frozen=True)
class Limits:
    """Per-device safety limits, each positive; math.inf (or None for the watchdog): off.

    NaN, zero and negative values are refused (ValueError naming the field): a NaN compares
    false and would switch a limit off silently. A watchdog of math.inf is off, like None.
    """

    max_force: float = math.inf  # N, |force| written to the device
    max_velocity: float = math.inf  # m/s, beyond it: zero force
    watchdog: float | None = None  # s without a new packet from the other site: zero force

    def __post_init__(self):
        for name, unit in (("max_force", "N"), ("max_velocity", "m/s"), ("watchdog", "s")):
            value = getattr(self, name)
            if name == "watchdog" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                off = "None or math.inf" if name == "watchdog" else "math.inf"
                raise ValueError(f"Limits.{name} must be a positive number of {unit} ({off}: "
                                 f"off), got {value!r}")


class StepOrderError(RuntimeError):
    """A site's calls out of order: per sample sense, receive, then command."""


def largest_delay(scenario) -> int:
    """The longest the scenario's channel holds a packet back inside the run [samples]."""
    from telepass.sim.channel import tables

    found = tables(scenario)
    if found is None:
        return 0
    n = scenario.n_samples + 1
    longest = 0
    for t in found:
        index = np.flatnonzero(t.arrival >= 0)
        if index.size:
            longest = max(longest, int(np.max(np.minimum(t.arrival[index], n) - index)))
    return longest


class Command(NamedTuple):
    """What `command` decided at one sample (an n-DOF site's forces: 3-tuples, x y z)."""

    force: float  # N, written to the device (after the safety layer)
    F: float  # N, the controller's command before its passivity controller
    F_pas: float  # N, the passivity controller's part
    F_held: float  # N, the saturated sum the offline kernel holds
    held: int  # sample of the other site's packet used (-1: none yet)
    safe: str  # "" or why the force was replaced: watchdog, velocity, non-finite


@dataclass
class Events:
    """Counts and first samples of the safety layer's interventions."""

    watchdog: int = 0
    velocity: int = 0
    nonfinite: int = 0
    force_limited: int = 0
    first: dict = field(default_factory=dict)  # reason -> first sample

    def add(self, reason: str, k: int) -> None:
        setattr(self, reason.replace("-", ""), getattr(self, reason.replace("-", "")) + 1)
        self.first.setdefault(reason, k)


class Site:
    """One site: its parameters, state, sender and receiver, and the safety layer."""

    def __init__(self, params: SiteParams, q0_measured: float, other_q0_measured: float,
                 limits: Limits = Limits(), window: int = DEFAULT_WINDOW,
                 key: bytes | None = None, reach: int = 0, history: int | None = None):
        """`key`: the session key (None: a random one); `reach`: the channel's largest delay
        [samples]; `history`: the sender's ring (None: reach + window + 1)."""
        self.params = params
        self.master = bool(params.is_master)
        self.limits = limits
        self.key = new_key() if key is None else bytes(key)
        self._row = site_row(params)
        self._state = state_row(initial_state(q0_measured))
        self.sender = Sender(self.key, window=window, from_master=self.master,
                             history=reach + window + 1 if history is None else history)
        rate = float(params.sample_rate)
        self.receiver = Receiver(tuple(float(v) for v in at_rest(other_q0_measured)), self.key,
                                 from_master=not self.master, reach=reach,
                                 lead=math.ceil(LEAD_S * rate))
        self._rest = tuple(float(v) for v in at_rest(q0_measured))
        self._meas = np.zeros(4)
        self._own = np.zeros(PACKET_FIELDS)
        self._other = np.zeros(PACKET_FIELDS)
        self._out = np.zeros(3)
        self._start(rate)

    def _start(self, rate: float) -> None:
        """The sample counter, the order checks and the safety layer, at sample 0."""
        self.sender.echo_from = self.receiver  # each datagram echoes the newest one received
        self.events = Events()
        self.k = 0  # the current sample
        self._refused = False
        self._last_new = 0  # sample at which a new packet of the other site was last held
        self._sensed = False  # sense came for sample k, command not yet
        limits = self.limits
        self._watchdog = (None if limits.watchdog is None or math.isinf(limits.watchdog)
                          else max(1, math.ceil(limits.watchdog * rate)))

    @classmethod
    def from_scenario(cls, scenario, master: bool, tdpc: str | None = None,
                      limits: Limits = Limits(), window: int = DEFAULT_WINDOW,
                      key: bytes | None = None) -> Site:
        from telepass.config.presets import resolve

        options = resolve(scenario.tdpc, tdpc)
        sites = site_parameters(scenario, options)
        params = sites[0 if master else 1]
        qm0 = float(quantise(scenario.master.initial_position, sites[0].resolution))
        qs0 = float(quantise(scenario.slave.initial_position, sites[1].resolution))
        return cls(params, qm0 if master else qs0, qs0 if master else qm0, limits, window, key,
                   largest_delay(scenario))

    @property
    def state(self):
        """The `telepass.sim.sites.SiteState` after the last command."""
        return state_of(self._state)

    @property
    def packet(self) -> tuple:
        """This sample's own packet (the `telepass.sim.sites.Packet` fields)."""
        return tuple(self._own.tolist())

    def sense(self, m: Measurement, send: bool = True) -> bytes | None:
        """Phase 1: this sample's packet from the device's measurement, as the datagram to send
        now (None when the measurement was refused: not finite, or with `send=False`: a loop
        that sends later takes `site.sender.datagram(sample, tick)`)."""
        if self._sensed:
            raise StepOrderError(f"sense called twice for sample {self.k}: command first")
        self._sensed = True
        if not self._sensed_into(m):
            self._refused = True
            self.events.add("non-finite", self.k)
            k = self.k  # the other site gets a hold: the last readings, no energy
            last = self.sender.payload(k - 1) if k else self._rest
            self.sender.record(k, no_energy(last, self.sender.layout))
            return None
        self._refused = False
        self.sender.record(self.k, self._sent())
        return self.sender.datagram(self.k, self.k) if send else None

    def _sensed_into(self, m: Measurement) -> bool:
        """Phase 1 into `_own`, or False (nothing done) when `m` is not finite."""
        if not (math.isfinite(m.q) and math.isfinite(m.F) and math.isfinite(m.noise)
                and (math.isfinite(m.v) or not self.params.velocity_measured)):
            return False
        meas = self._meas
        meas[0], meas[1], meas[2], meas[3] = m.q, m.v if math.isfinite(m.v) else 0.0, m.F, m.noise
        sense_into(self._row, self._state, meas, self._own)
        return True

    def _sent(self) -> tuple:
        """This sample's packet as the sender carries it."""
        return self.packet

    def receive(self, data: bytes) -> None:
        """A datagram from the other site (checked; bad ones are counted and dropped)."""
        self.receiver.receive(data, self.k)

    def command(self) -> Command:
        """Phase 2: the force to hold until the next sample, from the newest packet held."""
        if not self._sensed:
            raise StepOrderError(f"command called for sample {self.k} without its sense "
                                 "(sense, receive, command: once each per sample)")
        self._sensed = False
        k = self.k
        self.k += 1
        held_before = self.receiver.held_sample
        other = self.receiver.held(k)
        held = self.receiver.held_sample
        if held != held_before:
            self._last_new = k
        zero = self.ZERO
        if self._refused:  # no measurement this sample: the state stays, the force is zero
            return Command(zero, math.nan, math.nan, math.nan, held, "non-finite")
        F, F_pas, F_held = self._commanded(other)
        force, safe = F_held, ""
        lim = self.limits
        if self._watchdog is not None and k - self._last_new > self._watchdog:
            force, safe = zero, "watchdog"
        elif self._speed() > lim.max_velocity:
            force, safe = zero, "velocity"
        elif not self._finite(force):
            force, safe = zero, "non-finite"
        if safe:
            self.events.add(safe, k)
        else:
            force = self._bounded(force, k)
        return Command(force, F, F_pas, F_held, held, safe)

    ZERO = 0.0  # the force of a site that holds none

    def _commanded(self, other: tuple) -> tuple:
        """Phase 2 on the packet held of the other: (F, F_pas, F_held)."""
        self._other[:] = other
        command_into(self._row, self._state, self._own, self._other, self._out)
        return tuple(self._out.tolist())

    def _speed(self) -> float:
        """|v| of this sample's velocity estimate [m/s]."""
        return abs(self._own[1])

    @staticmethod
    def _finite(force) -> bool:
        return math.isfinite(force)

    def _bounded(self, force, k: int):
        """`force` within `limits.max_force` (counted when it acts)."""
        if abs(force) > self.limits.max_force:
            force = math.copysign(self.limits.max_force, force)
            self.events.add("force_limited", k)
        return force

    def step(self, m: Measurement, arrived: list[bytes] = ()) -> tuple[Command, bytes | None]:
        """sense, receive `arrived`, command in one call (the other site's packet of this
        sample is not waited for: for a delayed channel)."""
        data = self.sense(m)
        for d in arrived:
            self.receive(d)
        return self.command(), data


def site_pair(scenario, tdpc: str | None = None, **kwargs) -> tuple[Site, Site]:
    """The master and the slave site of a scenario sharing one fresh session key."""
    key = kwargs.pop("key", None) or new_key()
    return MasterSite(scenario, tdpc, key=key, **kwargs), SlaveSite(scenario, tdpc, key=key,
                                                                      **kwargs)


def MasterSite(scenario, tdpc: str | None = None, **kwargs) -> Site:  # noqa: N802
    """The master site of a scenario (`Site.from_scenario`)."""
    return Site.from_scenario(scenario, True, tdpc, **kwargs)


def SlaveSite(scenario, tdpc: str | None = None, **kwargs) -> Site:  # noqa: N802
    """The slave site of a scenario (`Site.from_scenario`)."""
    return Site.from_scenario(scenario, False, tdpc, **kwargs)
