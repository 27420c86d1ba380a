"""The bilateral controllers as gain matrices (numpy only: the frequency-domain analysis uses
them without loading the compiled simulation; `telepass.controllers.apply` applies them).

Every controller type is a static linear map from the sampled measurements
``y = (q_m, q_s, v_m, v_s, F_h, F_e)`` to the actuator commands ``(F_m, F_s) = G y``.
"""

from __future__ import annotations

import numpy as np

from telepass.config.schema import PD, Controller

MEASUREMENTS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_e")
COMMANDS = ("F_m", "F_s")
FOUR_CHANNEL_PD = ("cm", "cs", "c1", "c4")
FOUR_CHANNEL_FORCE = ("c2", "c3", "c5", "c6")


def gain_matrix(controller: Controller) -> np.ndarray:
    """The 2x6 gain matrix G of `controller`: rows (F_m, F_s), columns `MEASUREMENTS`.

    position-force, eq. (2): F_m = lam F_e,  F_s = Kp (mu q_m - q_s) - Kv v_s.
    position-position: the coupling on the position and velocity differences,
    F_s = Kp (mu q_m - q_s) + Kv (mu v_m - v_s),  F_m = -lam F_s.
    position-position-reflected (earlier versions' position-position): eq. (2)'s slave PD, with
    the slave's absolute damping -Kv v_s, and F_m = -lam F_s.
    four-channel: `four_channel_blocks`, `four_channel_matrix`.
    gain-matrix: `controller.gains` as given.
    state-space: D, the direct feedthrough (`state_space`, `static_gain`).
    """
    kp, kv = controller.kp, controller.kv
    mu, lam = controller.position_scale, controller.force_scale
    if controller.type == "gain-matrix":
        return np.array(controller.gains, dtype=float)
    if controller.type == "state-space":  # its direct feedthrough; `state_space` has the rest
        return np.array(controller.D, dtype=float)
    if controller.type == "four-channel":
        return four_channel_matrix(four_channel_blocks(controller))
    slave_pd = np.array([kp * mu, -kp, 0.0, -kv, 0.0, 0.0])
    if controller.type == "position-force":
        master = np.array([0.0, 0.0, 0.0, 0.0, 0.0, lam])
    elif controller.type == "position-position-reflected":
        master = -lam * slave_pd
    elif controller.type == "position-position":
        slave_pd = np.array([kp * mu, -kp, kv * mu, -kv, 0.0, 0.0])
        master = -lam * slave_pd
    else:  # pragma: no cover - the schema admits no other type
        raise ValueError(f"unknown controller type {controller.type!r}")
    return np.vstack([master, slave_pd])


def four_channel_blocks(controller: Controller) -> dict:
    """The eight blocks of a four-channel controller, each set one or its default.

    PD blocks (C = kv + kp/s on a velocity) as `PD`, force blocks as floats. The defaults are
    the practical four-channel controller of Hashtrudi-Zaad and Salcudean (2001) scaled by
    (mu, lam): the position-position coupling of the same kp, kv, C_s = kv + kp/s,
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


def four_channel_matrix(b: dict) -> np.ndarray:
    """The gain matrix of four-channel blocks `b` (`four_channel_blocks`), in telepass's signs
    (F_e the environment's force on the slave, README "Four-channel"):

        F_m = -C_m v_m - C4 v_s + C6 F_h + C2 F_e
        F_s =  C1 v_m - C_s v_s + C3 F_h + C5 F_e

    each PD block C = kv + kp/s contributing kp on the position and kv on the velocity.
    """
    cm, cs, c1, c4 = (b[name] for name in FOUR_CHANNEL_PD)
    return np.array([
        [-cm.kp, -c4.kp, -cm.kv, -c4.kv, b["c6"], b["c2"]],
        [c1.kp, -cs.kp, c1.kv, -cs.kv, b["c3"], b["c5"]],
    ])


def state_space(controller: Controller):
    """(A, B, C, D) of a state-space controller as arrays, or None for a static type."""
    if controller.type != "state-space":
        return None
    return tuple(np.array(getattr(controller, k), dtype=float) for k in ("A", "B", "C", "D"))


def static_gain(controller: Controller) -> np.ndarray:
    """The gain matrix a static type applies; for a state-space controller its gain at
    z = 1 (constant measurements), D + C (I - A)^-1 B, or D where I - A is singular (an
    integrator: no constant gain)."""
    ss = state_space(controller)
    if ss is None:
        return gain_matrix(controller)
    A, B, C, D = ss
    try:
        return D + C @ np.linalg.solve(np.eye(len(A)) - A, B)
    except np.linalg.LinAlgError:
        return D


def transfer(ss, z: np.ndarray) -> np.ndarray:
    """K(z) = C (z I - A)^-1 B + D of a state-space controller at each z, shape
    (2, 6) + z.shape."""
    A, B, C, D = ss
    z = np.asarray(z, dtype=complex)
    flat = z.reshape(-1)
    X = np.linalg.solve(flat[:, None, None] * np.eye(len(A)) - A,
                        np.broadcast_to(B, (len(flat), *B.shape)))
    return np.moveaxis(C @ X + D, 0, -1).reshape((2, 6) + z.shape)


def scaled_controller(controller: Controller, force_scale: float) -> Controller:
    """`controller` with the force scale lam set to `force_scale` (the mu*lam searches of the
    frequency-domain design and of `complementarity`).

    A built-in type (and the four-channel defaults) is recomputed from its parameters; blocks
    set one by one do not change. A `gain-matrix` controller scales its master row, and a
    `state-space` one its master output row (C and D), whose entries the built-in types all
    make proportional to lam, by `force_scale / force_scale` of the scenario: equal to the
    built-in's matrix, equal results (bit for bit when the ratio's rounding is exact, as for
    the paper's lam = 0.5).
    """
    ratio = force_scale / controller.force_scale
    update: dict = {"force_scale": force_scale}
    for key in ("gains", "C", "D") if controller.type in ("gain-matrix", "state-space") else ():
        rows = getattr(controller, key)
        if rows is not None:
            scaled = np.array(rows, dtype=float)
            scaled[0] *= ratio
            update[key] = scaled.tolist()
    return controller.model_copy(update=update)


def gain_matrix_at(controller: Controller, force_scale: float) -> np.ndarray:
    """The gain matrix of `scaled_controller(controller, force_scale)`."""
    return gain_matrix(scaled_controller(controller, force_scale))


def force_scale_overrides(controller: Controller, force_scale: float) -> dict:
    """Scenario overrides that set lam to `force_scale` as `scaled_controller` does (a sweep
    over mu*lam, `telepass.complementarity`)."""
    scaled = scaled_controller(controller, force_scale)
    return {f"controller.{key}": getattr(scaled, key) for key in ("force_scale", "gains", "C",
                                                                   "D")
            if getattr(scaled, key) != getattr(controller, key) or key == "force_scale"}
