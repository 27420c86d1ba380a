"""What a controller type is made of: the record each type's module fills in, and the
measurement and command order every gain matrix uses (no schema: the schema reads the types
through `telepass.controllers.registry`).

A controller maps the sampled measurements ``y = MEASUREMENTS`` to the commands
``(F_m, F_s) = G y``, G a 2x6 gain matrix (rows `COMMANDS`); a type with a state of its own
adds ``C x`` and updates ``x <- A x + B y``, G being then its direct feedthrough D. The
functions take the scenario's `[controller]` table (`telepass.config.schema.Controller`) and
return plain rows of numbers (`telepass.controllers.gains` makes arrays of them): a type
module, like the schema that reads it, needs no numpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

MEASUREMENTS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_e")
COMMANDS = ("F_m", "F_s")
GAIN_ROW = len(MEASUREMENTS)
# the most states a type may keep: each site holds a copy in registers (`telepass.sim.sites`)
MAX_ORDER = 4


def _none(controller: Any) -> None:
    return None


def _built_from_lam(controller: Any, ratio: float) -> dict:
    return {}


@dataclass(frozen=True)
class ControllerType:
    """One controller type, as its module declares it (`TYPE`) and the registry finds it.

    Only `name` and `gain_matrix` are required; the defaults describe a static type built
    from kp, kv, position_scale (mu) and force_scale (lam) alone, with no keys of its own.
    """

    name: str  # the `controller.type` that selects it
    # (controller) -> the 2x6 G as two rows (COMMANDS) of six (MEASUREMENTS); with a state, D
    gain_matrix: Callable[[Any], list]
    keys: tuple[str, ...] = ()  # its own [controller] keys; the schema refuses them elsewhere
    # (controller) -> None, or ValueError("key: problem") for its own keys' values
    validate: Callable[[Any], None] = _none
    # (controller) -> (A, B, C, D) as rows, of a type with a state of its own; None: static.
    # Site split (`telepass.sim.sites`): each site applies its row of G (and of C, on its own
    # copy of x, updated from its own view of y); what its row reads of the other site's
    # measurements (the master's of q_s, v_s, F_e, the slave's of q_m, v_m, F_h) comes in the
    # newest packet received. The frequency-domain models substitute v = s q in G, or
    # K(z) = C (zI - A)^-1 B + D at z = e^{sT} for a state (`telepass.controllers.gains.transfer`).
    state_space: Callable[[Any], tuple | None] = _none
    # Why the per-port presets cannot split it between the sites (None: they can, when its
    # slave row follows the master)
    no_per_port: str | None = None
    # (controller, ratio) -> the key updates that scale its master row by ratio when lam
    # does (the mu*lam searches); {}: G is rebuilt from lam
    scaled: Callable[[Any, float], dict] = _built_from_lam
    # (controller) -> the key to blame for gains not built from kp, kv, mu, lam (None: built
    # from them, and the frequency-domain checks name those fields)
    gain_key: Callable[[Any], str | None] = _none
    # the key that sets the slave's gain on the operator force F_h (refused over a delay)
    operator_force_key: str = "controller.type"
    # the master's command carries the slave's PD scaled by lam (F_m = -lam F_s): its rates
    # enter the frequency-domain range checks
    master_pd: bool = True


def scale_master_row(rows: list[list[float]], ratio: float) -> list[list[float]]:
    """`rows` as floats, its first half (the master's command: one row, or one per axis of
    an n-DOF gain matrix) times `ratio`."""
    half = len(rows) // 2
    return [[float(g) * ratio for g in row] if i < half else [float(g) for g in row]
            for i, row in enumerate(rows)]
