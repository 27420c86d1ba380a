"""The compiled per-sample step of one site, over flat arrays a Python loop can own.

The offline kernel (`telepass.sim.loop.run_sites`) calls `telepass.sim.sites.sense` and
`telepass.sim.sites.command` on small records inside compiled code. A real-time loop calls the
very same two functions once per sample through the thin compiled wrappers here, which only
move numbers between flat float64 arrays and those records (numba unboxes an array in well
under a microsecond, a 22-field record in far more):

- `sense_into(params, state, measurement, packet)`: phase 1, the site's `Packet` of this sample
  into `packet`;
- `command_into(params, state, own, other, out)`: phase 2, updates `state` in place and writes
  (F, F_pas, F_held) into `out`.

`params` is `telepass.sim.sites.site_row(SiteParams)`, `state` is `state_row(SiteState)`,
a packet `state_row(Packet)`, `measurement` `state_row(Measurement)`
(`telepass.realtime.devices.Measurement`): each a record's row (`telepass.sim.records`).
"""

from __future__ import annotations

from functools import partial

from numba import njit

from telepass.realtime.devices import Measurement
from telepass.sim.jit import JIT
from telepass.sim.records import from_row, reader, to_row, width, writer
from telepass.sim.sites import Packet, SiteState, command, sense, site_from_row

STATE_FIELDS = width(SiteState)
PACKET_FIELDS = width(Packet)
MEASUREMENT_FIELDS = width(Measurement)

state_row = to_row  # a SiteState, Packet or Measurement as its flat float64 array
state_of = partial(from_row, SiteState)  # the inverse for a SiteState, in Python
_state = reader(SiteState, inline=True)
_packet = reader(Packet, inline=True)
_measurement = reader(Measurement, inline=True)
_store_state = writer(SiteState)
_store_packet = writer(Packet)


@njit(**JIT)
def sense_into(params, state, measurement, packet):
    """Phase 1 (`telepass.sim.sites.sense`): this sample's packet into `packet`."""
    m = _measurement(measurement)
    _store_packet(packet, sense(site_from_row(params), _state(state), m.q, m.v, m.F, m.noise))


@njit(**JIT)
def command_into(params, state, own, other, out):
    """Phase 2 (`telepass.sim.sites.command`): `state` in place, (F, F_pas, F_held) into `out`."""
    s, F, F_pas = command(site_from_row(params), _state(state), _packet(own), _packet(other))
    _store_state(state, s)
    out[0], out[1], out[2] = F, F_pas, s.F_held
