"""Lawrence's (1993) four-channel controller: local position controllers C_m, C_s, the
channels C1 (master velocity -> slave), C2 (environment force -> master), C3 (operator force
-> slave), C4 (slave velocity -> master) and local force feedback C5 (slave), C6 (master).
Its two-port in closed form is `telepass.controllers.lawrence`.

In telepass's signs (F_e the environment's force on the slave, README "Four-channel"):

    F_m = -C_m v_m - C4 v_s + C6 F_h + C2 F_e
    F_s =  C1 v_m - C_s v_s + C3 F_h + C5 F_e

each PD block C = kv + kp/s contributing kp on the position and kv on the velocity.
"""

from __future__ import annotations

from telepass.config.strict import Strict
from telepass.controllers.kind import ControllerType

NAME = "four-channel"
PD_BLOCKS = ("cm", "cs", "c1", "c4")
FORCE_BLOCKS = ("c2", "c3", "c5", "c6")


class PD(Strict):
    """A PD-type block of the four-channel controller, C(s) = kv + kp / s on a velocity: force
    kp q + kv v on the measured position q and velocity v."""

    kp: float = 0.0  # N/m
    kv: float = 0.0  # Ns/m


class FourChannelBlocks(Strict):
    """The `blocks` key: the blocks of the four-channel controller, each one left out taking
    its default (`four_channel_blocks`) from `kp`, `kv`, `position_scale`, `force_scale`."""

    cm: PD | None = None  # master's local position controller
    cs: PD | None = None  # slave's local position controller
    c1: PD | None = None  # master velocity -> slave force
    c4: PD | None = None  # slave velocity -> master force (sign as Lawrence's: F_m = -C4 v_s)
    c2: float | None = None  # environment force F_e -> master force
    c3: float | None = None  # operator force F_h -> slave force
    c5: float | None = None  # local force feedback at the slave (F_e)
    c6: float | None = None  # local force feedback at the master (F_h)


def four_channel_blocks(controller) -> dict:
    """The eight blocks of a four-channel controller, each set one or its default.

    PD blocks (C = kv + kp/s on a velocity) as `PD`, force blocks as floats. The defaults are
    the practical four-channel controller of Hashtrudi-Zaad and Salcudean (2001) scaled by
    (mu, lam): the coupling of `telepass.controllers.position_position` with the same kp, kv,
    C_s = kv + kp/s,
    C1 = mu C_s, C_m = lam mu C_s, C4 = -lam C_s, and the two force channels that meet
    Lawrence's force conditions for the scaled ideal (v_s = mu v_m, F_h = -lam F_e):
    C2 = lam (1 + C6), C3 = (1 + C5) / lam, with C5 = C6 = 0.
    """
    kp, kv = controller.kp, controller.kv
    mu, lam = controller.position_scale, controller.force_scale
    given = controller.blocks
    pick = (lambda name: getattr(given, name)) if given is not None else (lambda name: None)
    c5 = pick("c5") if pick("c5") is not None else 0.0
    c6 = pick("c6") if pick("c6") is not None else 0.0
    defaults = {
        "cs": PD(kp=kp, kv=kv), "c1": PD(kp=mu * kp, kv=mu * kv),
        "cm": PD(kp=lam * mu * kp, kv=lam * mu * kv), "c4": PD(kp=-lam * kp, kv=-lam * kv),
        "c2": lam * (1.0 + c6), "c3": (1.0 + c5) / lam, "c5": c5, "c6": c6,
    }
    return {name: pick(name) if pick(name) is not None else value
            for name, value in defaults.items()}


def four_channel_matrix(b: dict) -> list[list[float]]:
    """The gain matrix of four-channel blocks `b` (`four_channel_blocks`), as in the module's
    docstring."""
    cm, cs, c1, c4 = (b[name] for name in PD_BLOCKS)
    return [[-cm.kp, -c4.kp, -cm.kv, -c4.kv, b["c6"], b["c2"]],
            [c1.kp, -cs.kp, c1.kv, -cs.kv, b["c3"], b["c5"]]]


def gain_matrix(controller) -> list[list[float]]:
    return four_channel_matrix(four_channel_blocks(controller))


def _gain_key(controller) -> str | None:
    return "controller.blocks" if controller.blocks is not None else None


TYPE = ControllerType(NAME, gain_matrix, keys=("blocks",), gain_key=_gain_key,
                      operator_force_key="controller.blocks.c3")
