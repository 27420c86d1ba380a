"""A user gain matrix: `gains = [[...6], [...6]]`, rows (F_m, F_s), columns the measurements
y = (q_m, q_s, v_m, v_s, F_h, F_e), (F_m, F_s) = gains y. With dof > 1 the same on every
axis, or (2 dof) x (6 dof) on the axes (`telepass.controllers.gains_nd`)."""

from __future__ import annotations

import math

from telepass.controllers.kind import GAIN_ROW, ControllerType, scale_master_row

NAME = "gain-matrix"


def validate(controller) -> None:
    gains = controller.gains
    if gains is None:
        raise ValueError(f"gains: required by type {NAME!r} (two rows of six: F_m and F_s on "
                         "q_m, q_s, v_m, v_s, F_h, F_e)")
    rows = len(gains) // 2  # the axes of an n-DOF matrix (checked against dof by the scenario)
    if len(gains) not in (2, 4, 6) or any(len(row) != GAIN_ROW * rows for row in gains):
        raise ValueError(f"gains: must be two rows of six numbers (got {len(gains)} rows of "
                         f"{[len(r) for r in gains]}; with dof > 1 also 2 dof rows of 6 dof)")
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
