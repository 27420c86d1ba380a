"""The forms of a controller's keys on `dof` axes: a number (every axis), a list of `dof`, a
dof x dof position-scale matrix, a (2 dof) x (6 dof) gain matrix; checked against `dof`, and
eq. (15)'s one weight from them (numpy only: the schema and the presets read it)."""

from __future__ import annotations

import numpy as np

from telepass.errors import ScenarioError

PER_AXIS_KEYS = ("kp", "kv", "force_scale")  # a number or one per axis
SCALE_TOLERANCE = 1e-12  # relative: eq. (15)'s weights of the axes that count as one
SINGULAR = 1e12  # condition number above which a position-scale matrix counts as singular


def per_axis(value, dof: int) -> list[float]:
    """A per-axis key's `dof` values (a number: the same on every axis)."""
    return [float(v) for v in value] if isinstance(value, list) else [float(value)] * dof


def is_matrix(value) -> bool:
    """Whether a `position_scale` is given as a matrix (a list of rows)."""
    return isinstance(value, list) and bool(value) and isinstance(value[0], list)


def position_scale_matrix(controller, dof: int) -> np.ndarray:
    """P (dof x dof): mu I for a number, diag for a list, the matrix as given."""
    mu = controller.position_scale
    if is_matrix(mu):
        return np.array(mu, dtype=float)
    return np.diag(per_axis(mu, dof))


def check_axes(controller, dof: int) -> None:
    """Lists hold `dof` numbers (with dof = 1 a list of one becomes its number, as the
    devices' keys do); a position-scale matrix is dof x dof and invertible, and only for
    dof > 1; `gains` are 2 x 6 or (2 dof) x (6 dof). ValueError("controller.key: ...")."""
    for key in (*PER_AXIS_KEYS, "position_scale"):
        value = getattr(controller, key)
        if is_matrix(value):
            _check_matrix(value, dof)
        elif isinstance(value, list):
            if len(value) != dof:
                raise ValueError(f"controller.{key}: {len(value)} numbers for dof = {dof} "
                                 f"(give one per axis, or one number for every axis)")
            if dof == 1:
                object.__setattr__(controller, key, value[0])  # 1-DOF: the number, as before
    gains = controller.gains
    if gains is not None and len(gains) != 2 and len(gains) != 2 * dof:
        raise ValueError(f"controller.gains: {len(gains)} rows for dof = {dof} (two rows of "
                         f"six, applied on every axis, or {2 * dof} rows of {6 * dof})")


def _check_matrix(value: list[list[float]], dof: int) -> None:
    if dof == 1:
        raise ValueError("controller.position_scale: a matrix needs dof = 2 or 3 (with dof = 1 "
                         "give a number)")
    if len(value) != dof or any(len(row) != dof for row in value):
        raise ValueError(f"controller.position_scale: a {dof} x {dof} matrix for dof = {dof} "
                         f"(got rows of {[len(row) for row in value]})")
    P = np.array(value, dtype=float)
    if not np.all(np.isfinite(P)) or np.linalg.cond(P) > SINGULAR:
        raise ValueError(f"controller.position_scale: the matrix is singular (condition "
                         f"number {np.linalg.cond(P):.3g}): it must be invertible, a rotation "
                         f"between master and slave frames times a scale")


def polar(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, S), P = R S: R orthogonal (the frame map), S symmetric positive definite (the
    scale), from the SVD P = U W V^T: R = U V^T, S = V W V^T."""
    U, W, Vt = np.linalg.svd(P)
    return U @ Vt, Vt.T @ np.diag(W) @ Vt


def energy_scale(scenario) -> float:
    """Eq. (15)'s weight w of the slave's power, lam / mu in 1-DOF, as one number: lam / s
    for a position scale s R (`telepass.controllers.gains_nd`), lam_i / mu_i when that is
    the same on every axis. Refused, naming the key, when the axes' weights differ: no
    single storage function of the total energy."""
    c, dof = scenario.controller, scenario.dof
    if not isinstance(c.position_scale, list) and not isinstance(c.force_scale, list):
        return c.force_scale / c.position_scale  # 1-DOF and a number: bit for bit
    lam = per_axis(c.force_scale, dof)
    if is_matrix(c.position_scale):
        # S's scales have no axis of their own: one weight needs S = s I and one lam
        s = np.linalg.eigvalsh(polar(position_scale_matrix(c, dof))[1])
        w = [lam_i / float(s_j) for lam_i in lam for s_j in s]
    else:
        w = [lam_i / mu_i for lam_i, mu_i in zip(lam, per_axis(c.position_scale, dof),
                                                 strict=True)]
    if max(w) - min(w) > SCALE_TOLERANCE * max(w):
        raise ScenarioError(f"scenario '{scenario.name}'", "controller.position_scale",
                            f"eq. (15)'s weight lam/mu differs between the axes "
                            f"({', '.join(f'{x:.6g}' for x in w)}): one energy balance needs "
                            f"one weight (a scaled rotation s R, or force_scale in "
                            f"proportion to the per-axis scales)")
    return w[0]


def scales_along(controller, dof: int, n) -> tuple[float, float]:
    """(mu_n, lam_n): the position and force scales seen along the slave's unit direction
    `n` (the wall's normal), the numbers a 1-DOF metric of that direction takes. With the
    frame map of `telepass.controllers.gains_nd` (q_s = P q_m, F_h = -R^T diag(lam) F_e in
    the ideal), mu_n = |P^T n| and lam_n = |diag(lam) n|: for P = s R, s; for per-axis
    values and n along axis i, mu_i and lam_i. Numbers give themselves, bit for bit."""
    mu, lam = controller.position_scale, controller.force_scale
    n = np.asarray(n, dtype=float)
    mu_n = float(mu) if not isinstance(mu, list) else float(
        np.linalg.norm(position_scale_matrix(controller, dof).T @ n))
    lam_n = float(lam) if not isinstance(lam, list) else float(
        np.linalg.norm(np.asarray(lam, dtype=float) * n))
    return mu_n, lam_n
