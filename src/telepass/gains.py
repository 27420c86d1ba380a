"""The bilateral controllers as gain matrices (numpy only: the frequency-domain analysis uses
them without loading the compiled simulation; `telepass.controllers` applies them).

Every built-in controller is a static linear map from the sampled measurements
``y = (q_m, q_s, v_m, v_s, F_h, F_e)`` to the actuator commands ``(F_m, F_s) = G y``.
"""

from __future__ import annotations

import numpy as np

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
