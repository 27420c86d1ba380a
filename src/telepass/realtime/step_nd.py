"""The compiled per-sample step of one n-DOF site, over flat arrays a Python loop can own.

What `telepass.realtime.step` is for 1-DOF, on the n-DOF sites of `telepass.sim.nd.sites`:
the offline n-DOF kernel (`telepass.sim.nd.loop.run_sites_nd`) calls `sense_nd` and
`command_nd` on records inside compiled code; a real-time loop calls the very same two
functions once per sample through these wrappers, which only move numbers between flat
float64 arrays and the records:

- `sense_into_nd(params, state, measurement, packet)`: phase 1, the site's `PacketND` of this
  sample into `packet`;
- `command_into_nd(params, state, own, other, out)`: phase 2, updates `state` in place and
  writes (F x y z, F_pas x y z, F_held x y z) into `out` (9 floats).

`params` is `to_row(SiteParamsND)`, `state` `to_row(SiteStateND)`, a packet `to_row(PacketND)`
(N_AXES floats per field, whatever the dof: a dof = 2 site's z entries are 0), `measurement`
`to_row(MeasurementND)` (`telepass.realtime.devices_nd`).
"""

from __future__ import annotations

from functools import partial

from numba import njit

from telepass.realtime.devices_nd import MeasurementND
from telepass.sim.jit import JIT
from telepass.sim.nd.records import PacketND
from telepass.sim.nd.sites import SiteParamsND, SiteStateND, command_nd, sense_nd
from telepass.sim.records import from_row, reader, width, writer

STATE_FIELDS_ND = width(SiteStateND)
PACKET_FIELDS_ND = width(PacketND)
MEASUREMENT_FIELDS_ND = width(MeasurementND)

state_of_nd = partial(from_row, SiteStateND)  # a state row as its record, in Python
_params = reader(SiteParamsND, inline=True)
_state = reader(SiteStateND, inline=True)
_packet = reader(PacketND, inline=True)
_measurement = reader(MeasurementND, inline=True)
_store_state = writer(SiteStateND)
_store_packet = writer(PacketND)


@njit(**JIT)
def sense_into_nd(params, state, measurement, packet):
    """Phase 1 (`telepass.sim.nd.sites.sense_nd`): this sample's packet into `packet`."""
    m = _measurement(measurement)
    _store_packet(packet, sense_nd(_params(params), _state(state), m.q, m.v, m.F, m.noise))


@njit(**JIT)
def command_into_nd(params, state, own, other, out):
    """Phase 2 (`telepass.sim.nd.sites.command_nd`): `state` in place, (F, F_pas, F_held),
    3 floats each, into `out`."""
    s, F, F_pas = command_nd(_params(params), _state(state), _packet(own), _packet(other))
    _store_state(state, s)
    for i in range(3):
        out[i] = F[i]
        out[3 + i] = F_pas[i]
        out[6 + i] = s.F_held[i]
