"""A discrete-time LTI controller at the sample rate, on y = (q_m, q_s, v_m, v_s, F_h, F_e):

    x(k+1) = A x(k) + B y(k),   (F_m, F_s) = C x(k) + D y(k)

keys `A` (n x n), `B` (n x 6), `C` (2 x n), `D` (2 x 6), 1 <= n <= MAX_ORDER, zero initial
state. Each site keeps its own copy of x, updated from its own view of y; the
frequency-domain models substitute its transfer K(z) at z = e^{sT}
(`telepass.controllers.gains.transfer`).
"""

from __future__ import annotations

from telepass.controllers.kind import GAIN_ROW, MAX_ORDER, ControllerType, scale_master_row

NAME = "state-space"
KEYS = ("A", "B", "C", "D")


def _shape(name: str, value, rows: int, cols: int) -> None:
    if value is None:
        raise ValueError(f"{name}: required by type {NAME!r} (x(k+1) = A x + B y, "
                         "(F_m, F_s) = C x + D y)")
    if len(value) != rows or any(len(row) != cols for row in value):
        raise ValueError(f"{name}: must be {rows} rows of {cols} numbers (got {len(value)} rows "
                         f"of {[len(r) for r in value]})")


def validate(controller) -> None:
    A = controller.A
    n = len(A) if A else 0
    if A is not None and not 1 <= n <= MAX_ORDER:
        raise ValueError(f"A: a {NAME} controller has 1 to {MAX_ORDER} states (got {n})")
    for name, rows, cols in (("A", n, n), ("B", n, GAIN_ROW), ("C", 2, n), ("D", 2, GAIN_ROW)):
        _shape(name, getattr(controller, name), rows, cols)


def state_space(controller) -> tuple:
    """(A, B, C, D)."""
    return tuple(getattr(controller, k) for k in KEYS)


def gain_matrix(controller) -> list[list[float]]:
    """D, the direct feedthrough; C x is added at each site."""
    return controller.D




def _scaled(controller, ratio: float) -> dict:
    """Its master output row (C and D) scales with lam, as the built-in types' master rows do."""
    return {key: scale_master_row(getattr(controller, key), ratio) for key in ("C", "D")}


TYPE = ControllerType(NAME, gain_matrix, keys=KEYS, validate=validate, state_space=state_space,
                      no_per_port="the slave's reference correction does not reach its state",
                      scaled=_scaled, gain_key=lambda controller: "controller.D")
