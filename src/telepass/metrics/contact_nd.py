"""Each wall's contacts in a dof > 1 run: its force on the slave, its presses and their verdicts.

A wall's force is a function of the slave's state and time (`telepass.sim.contact_forces`), so
it is recomputed here from the q_s, v_s rows: per sample the wall's penetration d, its outward
normal n there (a sphere's turns with the slave) and the normal force F_n. Its presses are
found by the 1-DOF `telepass.metrics.contact.press_table`, read along that normal: the slave at
-d (in contact below 0, so a plane's flights are its distances from the surface, a sphere's
too, a box's the largest excess along one axis), its speed n . v_s, and for the felt stiffness
the master's position, velocity and the operator's force along n_m, the master's direction
that mu maps onto n (n itself for a scalar mu). The operator pushes into the wall while the
set-point scaled to the slave, mu x_d, lies inside it. For the paper wall of a 1-DOF run this
finds exactly `press_table`'s presses (-d = q_s - q_w bit for bit; a unit test).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from telepass.metrics.axes import position_scale, vector
from telepass.metrics.contact import PRESS_FIELDS, contact_parameters, press_table
from telepass.sim.contact_forces import (
    PLANE,
    W_A,
    W_DAMPING,
    W_KIND,
    W_SCALAR,
    WALL_WIDTH,
    dot,
    normal_force,
    penetration,
    wall_row,
)
from telepass.sim.jit import JIT
from telepass.sim.models import stiffness_at


@njit(**JIT)
def wall_history(row, starts, stiffnesses, sample_rate, q, v, d, normals, F_n):
    """Fill d[k], normals[k] and F_n[k] of the wall of table row `row` (stiffness schedule
    `starts`, `stiffnesses`) at the slave's q[k], v[k] (rows of length n), sample k at
    k / sample_rate."""
    for k in range(q.shape[0]):
        d[k] = penetration(row, q[k], normals[k])
        K = stiffness_at(starts, stiffnesses, k / sample_rate)
        F_n[k] = normal_force(K, row[W_DAMPING], d[k], dot(normals[k], v[k]))


def paper_wall_row(env, dof: int) -> np.ndarray:
    """The paper wall as a wall-table row: the plane of normal `wall_normal` at
    `wall_position`, with `environment.damping`."""
    row = np.zeros(WALL_WIDTH)
    row[W_KIND], row[W_DAMPING], row[W_SCALAR] = PLANE, env.damping, env.wall_position
    row[W_A:W_A + dof] = env.wall_normal
    return row


class WallTrace:
    """One wall along a run: `key`, `type`, `d` (m, > 0 in contact), `normal` (samples, dof),
    `force` (N, the normal force's magnitude), `starts`, `stiffnesses` of its schedule."""

    def __init__(self, key, kind, row, segments, sample_rate, q_s, v_s):
        self.key, self.type, self.row = key, kind, row
        self.starts = np.array([s.start for s in segments])
        self.stiffnesses = np.array([s.stiffness for s in segments])
        n = q_s.shape[0]
        self.d, self.normal, self.force = np.empty(n), np.empty_like(q_s), np.empty(n)
        wall_history(row, self.starts, self.stiffnesses, sample_rate,
                     np.ascontiguousarray(q_s), np.ascontiguousarray(v_s), self.d,
                     self.normal, self.force)

    @property
    def touchable(self) -> bool:
        return bool(self.row[W_DAMPING] > 0.0 or (self.stiffnesses > 0.0).any())


def wall_traces(scenario, series) -> list[WallTrace]:
    """The paper wall (key `environment`, when it has one) and every `environment.walls.i`,
    along the run of `series` (a dof > 1 `Result`'s arrays)."""
    env, dof, rate = scenario.environment, scenario.dof, float(scenario.sample_rate)
    q_s, v_s = vector(series, "q_s", dof), vector(series, "v_s", dof)
    traces = []
    if env.has_wall:
        traces.append(WallTrace("environment", "plane", paper_wall_row(env, dof), env.segments,
                                rate, q_s, v_s))
    for i, wall in enumerate(env.walls):
        traces.append(WallTrace(f"environment.walls.{i}", wall.type, wall_row(wall),
                                wall.schedule(), rate, q_s, v_s))
    return traces


def _along(a: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Per sample a[k] . directions[k]."""
    return np.einsum("ij,ij->i", a, directions)


def wall_presses(scenario, series, trace: WallTrace, x_d: np.ndarray | None,
                 n_total: int) -> np.ndarray:
    """The press table (rows: `PRESS_FIELDS`) of one wall. `x_d`: the operator's set-point
    (samples, dof) at the samples, or None when unknown; `n_total`: the samples the run was
    to have (fewer in `series`: it diverged)."""
    n_valid = trace.d.shape[0]
    presses = np.empty((n_valid // 2 + 1, len(PRESS_FIELDS)))
    if not trace.touchable:
        return presses[:0]
    dof, mu = scenario.dof, position_scale(scenario)
    n_m = trace.normal @ mu  # mu^T n per sample: the master's direction mu maps onto n
    n_m /= np.linalg.norm(n_m, axis=1, keepdims=True)
    pushing = np.zeros(0, dtype=bool)
    if x_d is not None:
        inside = np.empty(n_valid)  # the penetration of mu x_d (its normal, force unused)
        wall_history(trace.row, trace.starts, trace.stiffnesses, float(scenario.sample_rate),
                     np.ascontiguousarray(x_d[:n_valid] @ mu.T), np.zeros((n_valid, dof)),
                     inside, np.empty((n_valid, dof)), np.empty(n_valid))
        pushing = inside > 0.0
    count = press_table(-trace.d, _along(vector(series, "v_s", dof), trace.normal),
                        _along(vector(series, "q_m", dof), n_m),
                        _along(vector(series, "v_m", dof), n_m),
                        _along(vector(series, "F_h", dof), n_m), pushing, n_valid,
                        n_valid < n_total, float(scenario.sample_rate), 0.0, trace.starts,
                        contact_parameters(scenario), presses)
    return presses[:count]
