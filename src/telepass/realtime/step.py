"""The compiled per-sample step of one site, over flat arrays a Python loop can own.

The offline kernel (`telepass.sim.loop.run_sites`) calls `telepass.sim.sites.sense` and
`telepass.sim.sites.command` on small records inside compiled code. A real-time loop calls the
very same two functions once per sample through the thin compiled wrappers here, which only
move numbers between flat float64 arrays and those records (numba unboxes an array in well
under a microsecond, a 22-field record in far more):

- `sense_into(params, state, measurement, packet)`: phase 1, the site's `Packet` of this sample
  into `packet` (8 floats, `Packet._fields` order);
- `command_into(params, state, own, other, out)`: phase 2, updates `state` in place and writes
  (F, F_pas, F_held) into `out`.

`params` is `telepass.sim.sites.site_row(SiteParams)`, `state` is `state_row(SiteState)` (fields in
order, booleans as 0/1, the state-space controller's state `xc` in place), `measurement` is
(q, v, F, noise).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from telepass.sim.jit import JIT
from telepass.sim.sites import Packet, SiteState, command, sense, site_from_row, site_row

N_XC = len(SiteState._field_defaults["xc"])  # the controller state: MAX_ORDER floats
STATE_FIELDS = len(SiteState._fields) - 1 + N_XC
PACKET_FIELDS = len(Packet._fields)


def state_row(s: SiteState) -> np.ndarray:
    """`s` as a flat float64 array (field order; `first` as 1.0 or 0.0; `xc` in place)."""
    return site_row(s)


def state_of(row: np.ndarray) -> SiteState:
    """The inverse of `state_row`, in Python."""
    values: list = [float(value) for value in row[:STATE_FIELDS - N_XC]]
    values[4] = bool(row[4] != 0.0)
    return SiteState(*values, tuple(float(v) for v in row[STATE_FIELDS - N_XC:]))


@njit(**JIT, inline="always")
def _state(r):
    return SiteState(r[0], r[1], r[2], r[3], r[4] != 0.0, r[5], r[6], r[7], r[8], r[9], r[10],
                     r[11], r[12], r[13], (r[14], r[15], r[16], r[17]))


@njit(**JIT, inline="always")
def _packet(r):
    return Packet(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7])


@njit(**JIT)
def sense_into(params, state, measurement, packet):
    """Phase 1 (`telepass.sim.sites.sense`): this sample's packet into `packet`."""
    p = site_from_row(params)
    pk = sense(p, _state(state), measurement[0], measurement[1], measurement[2],
               measurement[3])
    packet[0], packet[1], packet[2], packet[3] = pk.q, pk.v, pk.F, pk.dH
    packet[4], packet[5], packet[6], packet[7] = pk.dK, pk.dR, pk.E_in, pk.E_need


@njit(**JIT)
def command_into(params, state, own, other, out):
    """Phase 2 (`telepass.sim.sites.command`): `state` in place, (F, F_pas, F_held) into `out`."""
    p = site_from_row(params)
    s, F, F_pas = command(p, _state(state), _packet(own), _packet(other))
    state[0], state[1], state[2], state[3] = s.q_prev, s.v_prev, s.F_held, s.H
    state[4] = 1.0 if s.first else 0.0
    state[5], state[6], state[7], state[8], state[9] = s.E_in, s.E_out, s.credit, s.margin, s.unpaid
    state[10], state[11], state[12], state[13] = s.received, s.delta, s.refused, s.F_before
    state[14], state[15], state[16], state[17] = s.xc
    out[0], out[1], out[2] = F, F_pas, s.F_held
