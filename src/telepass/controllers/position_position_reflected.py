"""Position-position with the slave's absolute damping reflected (earlier versions'
position-position): eq. (2)'s slave PD, and the master is pushed back by lam times it.

    F_s = Kp (mu q_m - q_s) - Kv v_s,   F_m = -lam F_s
"""

from __future__ import annotations

from telepass.controllers.kind import ControllerType
from telepass.controllers.position_force import slave_pd

NAME = "position-position-reflected"


def gain_matrix(controller) -> list[list[float]]:
    slave = slave_pd(controller)
    return [[-controller.force_scale * g for g in slave], slave]


TYPE = ControllerType(NAME, gain_matrix)
