"""The human set-point x_d(t) and its rate at the kernel's stage times, bounded in memory.

The kernel needs the set-point at every half RK4 step, stage time i / (2 n_sub sample_rate).
A run of a size that fits `TABLE_MAX_BYTES` reads it from a table computed once with numpy and
shared, read-only, by every run that agrees on it (a sweep would otherwise spend its time on
the same sines); a longer run gets no table and the kernel evaluates the same expression
itself (`setpoint_at`). Both give the same numbers bit for bit: numpy's float64 sin/cos and
the scalar ones the compiled code calls are the same libm functions here, and a test holds
the two to `np.array_equal`.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from telepass.scenario import ConstantSetpoint, SineSetpoint

TABLE_MAX_BYTES = 4 * 2**20  # 15 s at 1 kHz and 2 RK4 steps per period take 0.96 MB
CACHED_TABLES = 16  # so the cache holds at most 64 MiB


def setpoint_parameters(sp: SineSetpoint | ConstantSetpoint) -> np.ndarray:
    """The flat numbers `setpoint_at` reads: (kind, offset, amplitude, w, phase, amplitude w).

    kind 1: a sine, offset + amplitude sin(w t + phase), w = 2 pi frequency; kind 0: a
    constant, whose position is in `offset`.
    """
    if sp.type == "sine":
        w = 2.0 * np.pi * sp.frequency
        return np.array([1.0, sp.offset, sp.amplitude, w, sp.phase, sp.amplitude * w])
    return np.array([0.0, sp.position, 0.0, 0.0, 0.0, 0.0])


def stage_count(n_samples: int, n_sub: int) -> int:
    """Stage times of a run: every half RK4 step of every period, and the last sample."""
    return n_samples * 2 * n_sub + 1


def table_bytes(n_samples: int, n_sub: int) -> int:
    """Bytes of the run's set-point table, 0 when it gets none (over `TABLE_MAX_BYTES`)."""
    size = 2 * stage_count(n_samples, n_sub) * 8
    return size if size <= TABLE_MAX_BYTES else 0


def setpoint_table(sp: SineSetpoint | ConstantSetpoint, sample_rate: float, n_samples: int,
                   n_sub: int) -> np.ndarray | None:
    """(x_d, rate) at every stage time, read-only and shared; None over the size limit."""
    if table_bytes(n_samples, n_sub) == 0:
        return None
    return _cached_table(sp, sample_rate, n_samples, n_sub)


@lru_cache(maxsize=CACHED_TABLES)
def _cached_table(sp: SineSetpoint | ConstantSetpoint, sample_rate: float, n_samples: int,
                  n_sub: int) -> np.ndarray:
    t = np.arange(stage_count(n_samples, n_sub)) / (2 * n_sub * sample_rate)
    if sp.type == "sine":
        w = 2.0 * np.pi * sp.frequency
        angle = w * t + sp.phase
        table = np.vstack([sp.offset + sp.amplitude * np.sin(angle),
                           sp.amplitude * w * np.cos(angle)])
    else:
        table = np.vstack([np.full_like(t, sp.position), np.zeros_like(t)])
    table.setflags(write=False)  # shared by every run that agrees on it
    return table


@njit(cache=True)
def setpoint_at(sp, t: float) -> tuple[float, float]:
    """x_d(t) and its rate from `setpoint_parameters`, as the table holds them."""
    if sp[0] == 0.0:
        return sp[1], 0.0
    angle = sp[3] * t + sp[4]
    return sp[1] + sp[2] * math.sin(angle), sp[5] * math.cos(angle)


@njit(cache=True)
def setpoint_stage(table, human, i, n_sub, sample_rate):
    """x_d and its rate at stage i, from the table, or computed when it is None, from
    `human` = (K_h, B_h, *`setpoint_parameters`) at t = i / (2 n_sub sample_rate).

    A None table is a type of its own: numba compiles the two cases apart, without the
    other's branch in the loop.
    """
    if table is None:
        return setpoint_at(human[2:], i / (2 * n_sub * sample_rate))
    return table[0, i], table[1, i]


@njit(cache=True)
def sample_setpoints(table, human, n_samples, n_sub, sample_rate):
    """x_d at samples k = 0 .. n_samples - 1 (stage k 2 n_sub), from the table or computed."""
    x_d = np.empty(n_samples)
    for k in range(n_samples):
        x_d[k] = setpoint_stage(table, human, k * 2 * n_sub, n_sub, sample_rate)[0]
    return x_d
