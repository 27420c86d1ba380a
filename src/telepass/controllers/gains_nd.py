"""The bilateral controller of a dof > 1 run as one gain matrix on the sites' vectors.

Rows (F_m x y z, F_s x y z), columns (q_m, q_s, v_m, v_s, F_h, F_e), each x y z: the 1-DOF
`GAIN_ROW` order with every signal a 3-vector (`telepass.sim.nd.N_AXES`). Axes beyond the
scenario's `dof` have zero rows and columns.

Per-axis values. `controller.kp`, `kv`, `force_scale` are a number (every axis) or a list of
`dof`; `position_scale` a number, a list (a diagonal scale) or a dof x dof matrix P. With a
number or a list, axis i is the 1-DOF type built from axis i's values (`axis_controller`): bit
for bit the 1-DOF matrix on that axis. A matrix P is a frame map between master and slave:
with its polar form P = R S (R orthogonal, S symmetric positive definite; P = s R for a scaled
rotation, S = s I), eq. (2) becomes

    F_s = Kp (P q_m - q_s) - Kv v_s,   F_m = lam R^T F_e

the slave's gains acting in the slave's frame on the master's motion mapped there, the
environment force mapped back by the rotation alone. Every type built from kp, kv, mu, lam is
made so: its 1-DOF matrix at mu = 1 on each axis, the master's positions and velocities
entering through P, its operator force through R, the master's row leaving through R^T
(`_framed`: for four-channel blocks given one by one, they are read in the slave's frame at
unit scale). Then eq. (13)'s ideal is q_s = P q_m, F_h = -lam R^T F_e, and the port power
F_h . v_m + w F_e . v_s vanishes on it for w = lam / s when S = s I: eq. (15)'s scale of a
scaled rotation is lam / s (`energy_scale`). A rotation moves no energy between the frames'
books, which is why the force is mapped back by R^T and not by P^T or P^-1.

A gain-matrix type's gains are 2 x 6 (applied on every axis) or (2 dof) x (6 dof) in this order.
"""

from __future__ import annotations

import numpy as np

from telepass.controllers import registry
from telepass.controllers.gain_matrix import NAME as GAIN_MATRIX
from telepass.controllers.gains import gain_matrix
from telepass.controllers.per_axis import (  # noqa: F401 (energy_scale: with the gains)
    PER_AXIS_KEYS,
    energy_scale,
    is_matrix,
    per_axis,
    polar,
    position_scale_matrix,
)
from telepass.errors import ScenarioError
from telepass.sim.nd import N_AXES

SIGNAL_BLOCKS = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_e")
SCALE_TOLERANCE = 1e-12  # relative: an off-diagonal entry that counts as 0
AXES = "xyz"


def _source(scenario) -> str:
    return f"scenario '{scenario.name}'"


def axis_controller(controller, axis: int, dof: int):
    """The 1-DOF `[controller]` of `axis`: its kp, kv, lam, and its mu (1 under a matrix
    position scale, which `gain_matrix_nd` applies as a frame map)."""
    update = {key: per_axis(getattr(controller, key), dof)[axis] for key in PER_AXIS_KEYS}
    mu = controller.position_scale
    update["position_scale"] = 1.0 if is_matrix(mu) else per_axis(mu, dof)[axis]
    return controller.model_copy(update=update)


def _placed(per_axis_G: list[np.ndarray]) -> np.ndarray:
    """The 2 x 6 matrices of the axes, each on its axis of the (2 N_AXES) x (6 N_AXES)."""
    out = np.zeros((2 * N_AXES, 6 * N_AXES))
    for i, G in enumerate(per_axis_G):
        out[i::N_AXES, i::N_AXES] = G
    return out


def _framed(G: np.ndarray, P: np.ndarray, dof: int) -> np.ndarray:
    """L G C: the master's q_m, v_m columns through P, its F_h column through R, the
    master's row out through R^T (module docstring)."""
    R, _ = polar(P)
    R3, P3 = np.eye(N_AXES), np.eye(N_AXES)
    R3[:dof, :dof], P3[:dof, :dof] = R, P
    I3 = np.eye(N_AXES)
    columns = np.zeros((6 * N_AXES, 6 * N_AXES))
    for j, map_ in enumerate((P3, I3, P3, I3, R3, I3)):
        columns[j * N_AXES:(j + 1) * N_AXES, j * N_AXES:(j + 1) * N_AXES] = map_
    rows = np.eye(2 * N_AXES)
    rows[:N_AXES, :N_AXES] = R3.T
    return rows @ G @ columns


def gain_matrix_nd(scenario) -> np.ndarray:
    """(2 N_AXES) x (6 N_AXES): the scenario's controller on the axes of `dof` (module
    docstring); a state-space type is refused for dof > 1 (no n-DOF form of its state)."""
    c, dof = scenario.controller, scenario.dof
    if dof > 1 and registry.of(c).state_space(c) is not None:
        raise ScenarioError(_source(scenario), "controller.type",
                            f"{c.type!r} runs 1-DOF only in this version (its state has "
                            f"no n-DOF form): use {GAIN_MATRIX!r} with (2 dof) x (6 dof) gains")
    if c.gains is not None and len(c.gains) == 2 * dof and dof > 1:
        return _user_gains(np.array(c.gains, dtype=float), dof)
    G = _placed([gain_matrix(axis_controller(c, i, dof)) for i in range(dof)])
    if is_matrix(c.position_scale) and c.gains is None:
        G = _framed(G, position_scale_matrix(c, dof), dof)
    return G


def _user_gains(gains: np.ndarray, dof: int) -> np.ndarray:
    """A (2 dof) x (6 dof) gain matrix, rows and columns of `dof` axes, on N_AXES."""
    out = np.zeros((2 * N_AXES, 6 * N_AXES))
    for r in range(2):
        for j in range(6):
            out[r * N_AXES:r * N_AXES + dof, j * N_AXES:j * N_AXES + dof] = \
                gains[r * dof:(r + 1) * dof, j * dof:(j + 1) * dof]
    return out


def block(G_nd: np.ndarray, site: int, signal: str) -> np.ndarray:
    """The 3 x 3 block of site 0 (master) or 1 (slave) on `signal` (one of SIGNAL_BLOCKS)."""
    j = SIGNAL_BLOCKS.index(signal)
    return G_nd[site * N_AXES:(site + 1) * N_AXES, j * N_AXES:(j + 1) * N_AXES]


def sensitivity_nd(scenario) -> np.ndarray:
    """S = G_s,qm T + G_s,vm (3 x 3): how the slave's command moves with a velocity
    correction of its reference of the master (`telepass.sim.ports.slave_correction`)."""
    G = gain_matrix_nd(scenario)
    T = 1.0 / float(scenario.sample_rate)
    return block(G, 1, "q_m") * T + block(G, 1, "v_m")


def _off_diagonal(b: np.ndarray) -> tuple[int, int] | None:
    """The first (row, column) of `b` off its diagonal that is not 0 (relative to b's
    largest entry), or None."""
    off = np.abs(b - np.diag(np.diag(b)))
    if not off.any() or off.max() <= SCALE_TOLERANCE * np.abs(b).max():
        return None
    i, j = np.unravel_index(int(np.argmax(off)), off.shape)
    return int(i), int(j)


def _pair(ij: tuple[int, int]) -> str:
    i, j = sorted(ij)
    return f"{AXES[i]} and {AXES[j]}"


def couples(scenario) -> str | None:
    """What couples the axes of the controller, as a phrase naming the key, or None."""
    c = scenario.controller
    if is_matrix(c.position_scale):
        ij = _off_diagonal(position_scale_matrix(c, scenario.dof))
        if ij is not None:
            return f"controller.position_scale couples {_pair(ij)}"
    G = gain_matrix_nd(scenario)
    key = "controller.gains" if c.gains is not None else "controller.type"
    for site, name in enumerate(("F_m", "F_s")):
        for signal in SIGNAL_BLOCKS:
            ij = _off_diagonal(block(G, site, signal))
            if ij is not None:
                return (f"{key} couples {_pair(ij)} ({name} {AXES[ij[0]]} "
                        f"on {signal} {AXES[ij[1]]})")
    return None
