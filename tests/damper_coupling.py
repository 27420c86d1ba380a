"""A controller type defined outside the package, as a new static type is added: the master and
the slave coupled by a damper alone (no position loop), the master pushed back by lam times
the slave's command,

    F_s = Kv (mu v_m - v_s),   F_m = -lam F_s

The whole type is this module; `tests/unit/test_controller_registry.py` registers it."""

from telepass.controllers.kind import ControllerType

NAME = "damper-coupling"


def gain_matrix(controller) -> list[list[float]]:
    kv, mu = controller.kv, controller.position_scale
    slave = [0.0, 0.0, kv * mu, -kv, 0.0, 0.0]
    return [[-controller.force_scale * g for g in slave], slave]


TYPE = ControllerType(NAME, gain_matrix)
