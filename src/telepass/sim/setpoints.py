"""The human set-point x_d(t) and its rate at the kernel's stage times, bounded in memory.

The kernel needs the set-point at every half RK4 step, stage time i / (2 n_sub sample_rate).
A run of a size that fits `TABLE_MAX_BYTES` reads it from a table computed once and shared,
read-only, by every run that agrees on it (a sweep would otherwise spend its time on the same
sines); a longer run gets no table and the kernel evaluates the same expression itself. Both
are `setpoint_at`, compiled (the table in one pass), so they give the same numbers bit for
bit, and a test holds them to `np.array_equal`. The metrics read x_d at the samples alone,
from a smaller table of their own (`sample_table`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from telepass.config.schema import ConstantSetpoint, SineSetpoint
from telepass.sim.jit import JIT

TABLE_MAX_BYTES = 4 * 2**20  # 15 s at 1 kHz and 2 RK4 steps per period take 0.96 MB
SAMPLE_TABLE_MAX_BYTES = 2**20  # x_d at the samples alone (the metrics'): 131 s at 1 kHz
CACHED_TABLES = 16  # so the caches hold at most 64 + 16 MiB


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
    table = np.empty((2, stage_count(n_samples, n_sub)))
    _fill_table(table, setpoint_parameters(sp), n_sub, sample_rate)
    table.setflags(write=False)  # shared by every run that agrees on it
    return table


@njit(**JIT)
def _fill_table(table, sp, n_sub, sample_rate):
    """table[:, i] = `setpoint_at(sp, i / (2 n_sub sample_rate))`: one pass, no temporaries."""
    for i in range(table.shape[1]):
        table[0, i], table[1, i] = setpoint_at(sp, i / (2 * n_sub * sample_rate))


@njit(**JIT)
def setpoint_at(sp, t: float) -> tuple[float, float]:
    """x_d(t) and its rate from `setpoint_parameters`, as the table holds them."""
    if sp[0] == 0.0:
        return sp[1], 0.0
    angle = sp[3] * t + sp[4]
    return sp[1] + sp[2] * math.sin(angle), sp[5] * math.cos(angle)


@njit(**JIT)
def setpoint_stage(table, human, i, n_sub, sample_rate):
    """x_d and its rate at stage i, from the table, or computed when it is None, from
    `human` = (K_h, B_h, *`setpoint_parameters`) at t = i / (2 n_sub sample_rate).

    A None table is a type of its own: numba compiles the two cases apart, without the
    other's branch in the loop.
    """
    if table is None:
        return setpoint_at(human[2:], i / (2 * n_sub * sample_rate))
    return table[0, i], table[1, i]


def sample_table(sp: SineSetpoint | ConstantSetpoint, sample_rate: float,
                 n_samples: int) -> np.ndarray:
    """x_d at samples k = 0 .. n_samples - 1, computed (`sample_setpoints`), read-only and
    shared by every run that agrees on it (a sweep's runs, repeated `simulate` calls)."""
    if 8 * n_samples > SAMPLE_TABLE_MAX_BYTES:  # a long run: its own, not kept
        return _sample_table(sp, sample_rate, n_samples)
    return _cached_sample_table(sp, sample_rate, n_samples)


def _sample_table(sp: SineSetpoint | ConstantSetpoint, sample_rate: float,
                  n_samples: int) -> np.ndarray:
    human = np.concatenate([[0.0, 0.0], setpoint_parameters(sp)])  # K_h, B_h are not read
    table = sample_setpoints(None, human, n_samples, 1, sample_rate)
    table.setflags(write=False)
    return table


_cached_sample_table = lru_cache(maxsize=CACHED_TABLES)(_sample_table)


def clear_caches() -> None:
    """Forget the shared tables (a benchmark timing their computation)."""
    _cached_table.cache_clear()
    _cached_sample_table.cache_clear()


@njit(**JIT)
def sample_setpoints(table, human, n_samples, n_sub, sample_rate):
    """x_d at samples k = 0 .. n_samples - 1 (stage k 2 n_sub), from the table or computed."""
    x_d = np.empty(n_samples)
    for k in range(n_samples):
        x_d[k] = setpoint_stage(table, human, k * 2 * n_sub, n_sub, sample_rate)[0]
    return x_d
