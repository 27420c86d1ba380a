"""Bilateral controllers, each described once as a gain matrix on the measurements.

Every built-in controller is a static linear map from the sampled measurements
``y = (q_m, q_s, v_m, v_s, F_h, F_e)`` to the actuator commands ``(F_m, F_s) = G y``
(`telepass.controllers.gains`, numpy only). The kernel applies `G` at every sample
(`controller_forces`,
compiled); the frequency-domain analysis substitutes ``v = s q`` in the same `G`, so
simulation and analysis can never disagree about parameters.
"""

from __future__ import annotations

from numba import njit

from telepass.controllers.gains import COMMANDS, MEASUREMENTS, gain_matrix
from telepass.sim.jit import JIT

__all__ = ["COMMANDS", "MEASUREMENTS", "controller_forces", "gain_matrix"]


@njit(**JIT)
def controller_forces(G, q_m: float, q_s: float, v_m: float, v_s: float, F_h: float, F_e: float):
    """Actuator commands (F_m, F_s) = G y at one sample."""
    F_m = G[0, 0] * q_m + G[0, 1] * q_s + G[0, 2] * v_m + G[0, 3] * v_s
    F_m += G[0, 4] * F_h + G[0, 5] * F_e
    F_s = G[1, 0] * q_m + G[1, 1] * q_s + G[1, 2] * v_m + G[1, 3] * v_s
    F_s += G[1, 4] * F_h + G[1, 5] * F_e
    return F_m, F_s
