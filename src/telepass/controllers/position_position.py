"""Position-position: the coupling acts on the position and velocity differences, so its
damping acts on the tracking error only.

    F_s = Kp (mu q_m - q_s) + Kv (mu v_m - v_s),   F_m = -lam F_s
"""

from __future__ import annotations

from telepass.controllers.kind import ControllerType

NAME = "position-position"


def gain_matrix(controller) -> list[list[float]]:
    kp, kv, mu = controller.kp, controller.kv, controller.position_scale
    slave = [kp * mu, -kp, kv * mu, -kv, 0.0, 0.0]
    return [[-controller.force_scale * g for g in slave], slave]


TYPE = ControllerType(NAME, gain_matrix)
