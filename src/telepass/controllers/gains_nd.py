"""The bilateral controller of a dof > 1 run as one gain matrix on the sites' vectors.

Rows (F_m x y z, F_s x y z), columns (q_m, q_s, v_m, v_s, F_h, F_e), each x y z: the 1-DOF
`GAIN_ROW` order with every signal a 3-vector (`telepass.sim.nd.N_AXES`). Axes beyond the
scenario's `dof` have zero rows and columns.
"""

from __future__ import annotations

import numpy as np

from telepass.controllers.gains import gain_matrix
from telepass.sim.nd import N_AXES

SIGNAL_BLOCKS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_e")


def gain_matrix_nd(scenario) -> np.ndarray:
    """(2 N_AXES) x (6 N_AXES): the 1-DOF gain matrix on every axis of `dof` (the same
    gains on each axis, identity position scaling)."""
    G = gain_matrix(scenario.controller)
    out = np.zeros((2 * N_AXES, 6 * N_AXES))
    for i in range(scenario.dof):
        out[i::N_AXES, i::N_AXES] = G
    return out


def block(G_nd: np.ndarray, site: int, signal: str) -> np.ndarray:
    """The 3 x 3 block of site 0 (master) or 1 (slave) on `signal` (one of SIGNAL_BLOCKS)."""
    j = SIGNAL_BLOCKS.index(signal)
    return G_nd[site * N_AXES:(site + 1) * N_AXES, j * N_AXES:(j + 1) * N_AXES]


def sensitivity_nd(scenario) -> np.ndarray:
    """S = G_s,qm T + G_s,vm (3 x 3): how the slave's command moves with a velocity
    correction of its reference of the master (`telepass.sim.ports.slave_correction`)."""
    G = gain_matrix_nd(scenario)
    T = 1.0 / float(scenario.sample_rate)
    return block(G, 1, "q_m") * T + block(G, 1, "v_m")


def couples(scenario) -> str | None:
    """What couples the axes of the controller, as a phrase naming the key, or None."""
    G = gain_matrix_nd(scenario)
    for site, name in enumerate(("F_m", "F_s")):
        for signal in SIGNAL_BLOCKS:
            b = block(G, site, signal)
            if np.any(b - np.diag(np.diag(b))):
                return f"controller: {name} on {signal} is not diagonal in the axes"
    return None
