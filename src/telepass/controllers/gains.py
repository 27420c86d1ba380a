"""A controller's gains, whatever its type (numpy only: the frequency-domain analysis uses
them without loading the compiled simulation; each site applies its row, `telepass.sim.sites`).

Every type maps the sampled measurements ``y = MEASUREMENTS`` to the commands
``(F_m, F_s) = G y``; a type with a state of its own (`state_space`) adds ``C x``, G being its
direct feedthrough D. Each function finds the controller's type in
`telepass.controllers.registry`; the types' own modules build the matrices.
"""

from __future__ import annotations

import numpy as np

from telepass.controllers import registry
from telepass.controllers.kind import COMMANDS, MEASUREMENTS

__all__ = ["COMMANDS", "MEASUREMENTS", "force_scale_overrides", "gain_matrix", "scaled_controller",
           "state_space", "static_gain", "transfer"]


def gain_matrix(controller) -> np.ndarray:
    """The 2x6 gain matrix G of `controller` (a `telepass.config.schema.Controller`): rows
    `COMMANDS`, columns `MEASUREMENTS`; for a type with a state, its direct feedthrough D."""
    return np.array(registry.of(controller).gain_matrix(controller), dtype=float)


def state_space(controller):
    """(A, B, C, D) of a controller with a state of its own as arrays, or None for a static one."""
    ss = registry.of(controller).state_space(controller)
    return None if ss is None else tuple(np.array(m, dtype=float) for m in ss)


def static_gain(controller) -> np.ndarray:
    """The gain matrix a static type applies; for a type with a state its gain at z = 1
    (constant measurements), D + C (I - A)^-1 B, or D where I - A is singular (an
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
    """K(z) = C (z I - A)^-1 B + D of the state-space form `ss` = (A, B, C, D) at each z,
    shape (2, 6) + z.shape: what the frequency-domain models substitute for a state."""
    A, B, C, D = ss
    z = np.asarray(z, dtype=complex)
    flat = z.reshape(-1)
    X = np.linalg.solve(flat[:, None, None] * np.eye(len(A)) - A,
                        np.broadcast_to(B, (len(flat), *B.shape)))
    return np.moveaxis(C @ X + D, 0, -1).reshape((2, 6) + z.shape)


def scaled_controller(controller, force_scale: float):
    """`controller` with the force scale lam set to `force_scale` (the mu*lam searches of the
    frequency-domain design and of `complementarity`).

    A type built from its parameters (and the default four-channel blocks) is recomputed from them;
    blocks set one by one do not change. A type with gains of its own scales its master row
    (`ControllerType.scaled`), whose entries the built-in types all make proportional to lam,
    by `force_scale / force_scale` of the scenario: equal to the built-in's matrix, equal
    results (bit for bit when the ratio's rounding is exact, as for the paper's lam = 0.5).
    """
    ratio = force_scale / controller.force_scale
    update = {"force_scale": force_scale, **registry.of(controller).scaled(controller, ratio)}
    return controller.model_copy(update=update)


def force_scale_overrides(controller, force_scale: float) -> dict:
    """Scenario overrides that set lam to `force_scale` as `scaled_controller` does (a sweep
    over mu*lam, `telepass.complementarity`)."""
    scaled = scaled_controller(controller, force_scale)
    keys = ("force_scale", *registry.of(controller).keys)
    return {f"controller.{key}": getattr(scaled, key) for key in keys
            if getattr(scaled, key) != getattr(controller, key) or key == "force_scale"}
