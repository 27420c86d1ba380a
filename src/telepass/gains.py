"""The bilateral controllers as gain matrices (numpy only: the frequency-domain analysis uses
them without loading the compiled simulation; `telepass.controllers` applies them).

Every controller type is a static linear map from the sampled measurements
``y = (q_m, q_s, v_m, v_s, F_h, F_e)`` to the actuator commands ``(F_m, F_s) = G y``.
"""

from __future__ import annotations

import numpy as np

from telepass.scenario import PD, Controller

MEASUREMENTS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_e")
COMMANDS = ("F_m", "F_s")
FOUR_CHANNEL_PD = ("cm", "cs", "c1", "c4")
FOUR_CHANNEL_FORCE = ("c2", "c3", "c5", "c6")


def gain_matrix(controller: Controller) -> np.ndarray:
    """The 2x6 gain matrix G of `controller`: rows (F_m, F_s), columns `MEASUREMENTS`.

    position-force, eq. (2): F_m = lam F_e,  F_s = Kp (mu q_m - q_s) - Kv v_s.
    position-position: the coupling on the position and velocity differences,
    F_s = Kp (mu q_m - q_s) + Kv (mu v_m - v_s),  F_m = -lam F_s.
    position-position-reflected (telepass < 0.x's position-position): eq. (2)'s slave PD, with
    the slave's absolute damping -Kv v_s, and F_m = -lam F_s.
    four-channel: `four_channel_blocks`, `four_channel_matrix`.
    gain-matrix: `controller.gains` as given.
    """
    kp, kv = controller.kp, controller.kv
    mu, lam = controller.position_scale, controller.force_scale
    if controller.type == "gain-matrix":
        return np.array(controller.gains, dtype=float)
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


def gain_matrix_at(controller: Controller, force_scale: float) -> np.ndarray:
    """The gain matrix with the force scale lam set to `force_scale` (mu*lam searches of the
    frequency-domain design).

    A built-in type (and the four-channel defaults) is recomputed from its parameters; blocks
    set one by one do not change. A `gain-matrix` controller scales its master row, whose
    entries the built-in types all make proportional to lam, by `force_scale / force_scale`
    of the scenario: equal to the built-in's matrix, equal results (bit for bit when the
    ratio's rounding is exact, as for the paper's lam = 0.5).
    """
    if controller.type == "gain-matrix":
        G = gain_matrix(controller)
        G[0] *= force_scale / controller.force_scale
        return G
    return gain_matrix(controller.model_copy(update={"force_scale": force_scale}))


def force_scale_overrides(controller: Controller, force_scale: float) -> dict:
    """Scenario overrides that set lam to `force_scale` as `gain_matrix_at` does (a sweep over
    mu*lam, `telepass.complementarity`): the gains too for a `gain-matrix` controller."""
    out: dict = {"controller.force_scale": force_scale}
    if controller.type == "gain-matrix":
        out["controller.gains"] = gain_matrix_at(controller, force_scale).tolist()
    return out
