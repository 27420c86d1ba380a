"""The records of the n-DOF sites that cross between them: what a site sends per sample.

Vectors are `Vec[N_AXES]` in the scenario's frame (x, y, z; a dof = 2 run leaves z at 0).
Energies are per energy channel (`telepass.sim.nd`): under `tdpc.energy = "total"` channel 0
holds the port's total and channels 1, 2 stay 0; under "per-axis" channel i is axis i.
The fields mean what `telepass.sim.sites.Packet`'s do, channel by channel.
"""

from __future__ import annotations

from typing import NamedTuple

from telepass.sim.nd import N_AXES
from telepass.sim.records import Vec


class PacketND(NamedTuple):
    """What an n-DOF site measured at one sample, and the energy it booked for the period
    before (its row: 9 x N_AXES floats, `telepass.sim.records`)."""

    q: Vec[N_AXES]  # m, encoder readings per axis
    v: Vec[N_AXES]  # m/s, velocity estimates per axis
    F: Vec[N_AXES]  # N, force-sensor readings per axis (F_h at the master, F_e at the slave)
    dH: Vec[N_AXES]  # J, eq. (7) at the site's actuator, per energy channel
    dK: Vec[N_AXES]  # J, eq. (11) change of the device's kinetic co-energy, per channel
    dR: Vec[N_AXES]  # J, eq. (12) friction of the device, per channel
    E_in: Vec[N_AXES]  # J, the site's input energy so far, per channel
    E_need: Vec[N_AXES]  # J, what it has received plus what it lacks now, per channel
    E_sent: Vec[N_AXES]  # J, two-layer: what its tank has sent so far, per channel
