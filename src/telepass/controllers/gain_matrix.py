"""A user gain matrix: `gains = [[...6], [...6]]`, rows (F_m, F_s), columns the measurements
y = (q_m, q_s, v_m, v_s, F_h, F_e), (F_m, F_s) = gains y."""

from __future__ import annotations

import math

from telepass.controllers.kind import GAIN_ROW, ControllerType, scale_master_row

NAME = "gain-matrix"


def validate(controller) -> None:
    gains = controller.gains
    if gains is None:
        raise ValueError(f"gains: required by type {NAME!r} (two rows of six: F_m and F_s on "
                         "q_m, q_s, v_m, v_s, F_h, F_e)")
    if len(gains) != 2 or any(len(row) != GAIN_ROW for row in gains):
        raise ValueError(f"gains: must be two rows of six numbers (got {len(gains)} rows of "
                         f"{[len(r) for r in gains]})")
    if not all(math.isfinite(g) for row in gains for g in row):
        raise ValueError("gains: must be finite numbers")


def gain_matrix(controller) -> list[list[float]]:
    return controller.gains


def _scaled(controller, ratio: float) -> dict:
    """Its master row scales with lam, as the built-in types' master rows do."""
    return {"gains": scale_master_row(controller.gains, ratio)}


TYPE = ControllerType(NAME, gain_matrix, keys=("gains",), validate=validate, scaled=_scaled,
                      gain_key=lambda controller: "controller.gains",
                      operator_force_key="controller.gains")
