"""The paper's position-force controller, eq. (2): the master feels the scaled environment
force, the slave's PD follows the scaled master position.

    F_m = lam F_e,   F_s = Kp (mu q_m - q_s) - Kv v_s
"""

from __future__ import annotations

from telepass.controllers.kind import ControllerType

NAME = "position-force"


def slave_pd(controller) -> list[float]:
    """Eq. (2)'s slave row on y: Kp (mu q_m - q_s) - Kv v_s."""
    kp, kv, mu = controller.kp, controller.kv, controller.position_scale
    return [kp * mu, -kp, 0.0, -kv, 0.0, 0.0]


def gain_matrix(controller) -> list[list[float]]:
    """G of eq. (2)."""
    return [[0.0, 0.0, 0.0, 0.0, 0.0, controller.force_scale], slave_pd(controller)]


TYPE = ControllerType(NAME, gain_matrix, master_pd=False)
