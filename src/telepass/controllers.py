"""Bilateral controllers, each described once as a gain matrix on the measurements.

Every built-in controller is a static linear map from the sampled measurements
``y = (q_m, q_s, v_m, v_s, F_h, F_e)`` to the actuator commands ``(F_m, F_s) = G y``. The
kernel applies `G` at every sample; the frequency-domain analysis substitutes ``v = s q`` in
the same `G`, so simulation and analysis can never disagree about parameters.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from telepass.scenario import Controller

MEASUREMENTS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_e")
COMMANDS = ("F_m", "F_s")


def gain_matrix(controller: Controller) -> np.ndarray:
    """The 2x6 gain matrix G of `controller`: rows (F_m, F_s), columns `MEASUREMENTS`.

    position-force, eq. (2): F_m = lam F_e,  F_s = Kp (mu q_m - q_s) - Kv v_s.
    position-position: the same slave PD, and F_m = -lam F_s (the slave's coupling force
    reflected to the master).
    """
    kp, kv = controller.kp, controller.kv
    mu, lam = controller.position_scale, controller.force_scale
    slave_pd = np.array([kp * mu, -kp, 0.0, -kv, 0.0, 0.0])
    if controller.type == "position-force":
        master = np.array([0.0, 0.0, 0.0, 0.0, 0.0, lam])
    elif controller.type == "position-position":
        master = -lam * slave_pd
    else:  # pragma: no cover - the schema admits no other type
        raise ValueError(f"unknown controller type {controller.type!r}")
    return np.vstack([master, slave_pd])


@njit(cache=True)
def controller_forces(G, q_m: float, q_s: float, v_m: float, v_s: float, F_h: float, F_e: float):
    """Actuator commands (F_m, F_s) = G y at one sample."""
    F_m = G[0, 0] * q_m + G[0, 1] * q_s + G[0, 2] * v_m + G[0, 3] * v_s
    F_m += G[0, 4] * F_h + G[0, 5] * F_e
    F_s = G[1, 0] * q_m + G[1, 1] * q_s + G[1, 2] * v_m + G[1, 3] * v_s
    F_s += G[1, 4] * F_h + G[1, 5] * F_e
    return F_m, F_s
