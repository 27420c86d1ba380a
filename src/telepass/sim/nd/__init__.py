"""The n-DOF run (dof = 2 or 3 translational axes): plant, sites and channel on vectors.

The 1-DOF kernel (`telepass.sim.loop`, `sites`, `ports`, `tanks`, `plant`) is untouched and
stays the only path of a dof = 1 scenario. Here every site's vectors have 3 components
(`N_AXES`; a dof = 2 run keeps its z axis at exactly 0 and does not report it), and every
energy is kept in `N_AXES` energy channels (`records.PacketND`): under `tdpc.energy = "total"`
channel 0 is the port's one observer on F . v and the others stay 0; under "per-axis" channel
i is axis i's own observer, run by the 1-DOF functions themselves.
"""

N_AXES = 3
