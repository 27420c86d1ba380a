"""Many runs in one compiled call: the same kernel and metrics as `simulate`, without Python
between runs and without keeping time series unless asked.

Each run is computed by exactly the same compiled `run_sites` and `summarise` as a single
`simulate` call, on exactly the same inputs, so a run's numbers do not depend on which batch,
thread, process or machine computed it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from telepass.config.presets import resolve
from telepass.config.schema import Scenario
from telepass.metrics.contact import PRESS_FIELDS
from telepass.metrics.summary import row_length, summarise, summary_parameters
from telepass.sim.jit import JIT
from telepass.sim.loop import run_sites
from telepass.sim.plant import Plant
from telepass.sim.setpoints import sample_table
from telepass.sim.signals import SIGNALS
from telepass.sim.simulate import site_inputs
from telepass.sim.sites import at_rest, initial_state, site_from_row, site_row

N_SIGNALS = len(SIGNALS)
N_PRESS_FIELDS = len(PRESS_FIELDS)


@njit(**JIT, nogil=True)
def run_batch(masters, slaves, q0_read, dev, q0, human, sp_tables, sp_index, sp_width, wall,
              starts, stiffs, n_segs, noise, received_f, received_b, n_periods, n_sub, summary,
              xd_tables, xd_index, rows, n_valid, series):
    """Run r = 0 .. R-1 with the r-th row of every per-run array; metrics into `rows[r]`.

    masters/slaves: `telepass.sim.sites.site_row` rows; q0_read: the sites' initial readings;
    dev[r] = (M_m, B_m, M_s, B_s), q0[r] = (q_m, q_s), human[r], wall[r] = (q_w, B_e), starts,
    stiffs: the fields of run r's `telepass.sim.plant.Plant`;
    `sp_tables[sp_index[r], :, :sp_width[r]]` is run r's set-point table (width 0: none, the
    kernel computes the set-point from `human[r]`); segment arrays are padded to the
    longest schedule (`n_segs[r]` entries are used); `noise[r]` is (2, 0) when no run of the
    batch is noisy, else padded with zeros; received_f/received_b: (R, 0) when every run has
    the ideal channel, else (R, samples) (`arange` for an ideal run, which is the same);
    `summary[r]` = `summary_parameters`; `xd_tables[xd_index[r], :samples]` is run r's
    set-point at its samples (`telepass.sim.setpoints.sample_table`, as `run_summary` has it).
    `series` is (R, signals, samples) to keep the time series, or (0, 0, 0) not to.
    """
    keep = series.shape[0] > 0
    # one output array for the whole batch: a run writes, and its metrics and kept series
    # read, its first n_valid samples only
    flat = np.empty(N_SIGNALS * (n_periods.max() + 1))
    for r in range(dev.shape[0]):
        n = n_periods[r]
        out = flat[:N_SIGNALS * (n + 1)].reshape((N_SIGNALS, n + 1))
        seg_starts = starts[r, :n_segs[r]]
        width = min(received_f.shape[1], n + 1)
        qm0, qs0 = q0_read[r, 0], q0_read[r, 1]
        plant = Plant(dev[r, 0], dev[r, 1], dev[r, 2], dev[r, 3], q0[r, 0], q0[r, 1], human[r],
                      wall[r, 0], wall[r, 1], seg_starts, stiffs[r, :n_segs[r]])
        sites = (site_from_row(masters[r]), site_from_row(slaves[r]), initial_state(qm0),
                 initial_state(qs0), at_rest(qm0), at_rest(qs0), plant)
        rest = (noise[r], received_f[r, :width], received_b[r, :width], n, n_sub[r], out)
        if sp_width[r] > 0:
            n_valid[r] = run_sites(*sites, sp_tables[sp_index[r], :, :sp_width[r]], *rest)
        else:
            n_valid[r] = run_sites(*sites, None, *rest)
        presses = np.empty(((n + 1) // 2 + 1, N_PRESS_FIELDS))  # press_capacity(n + 1)
        summarise(out, n_valid[r], n + 1, seg_starts, summary[r], xd_tables[xd_index[r], :n + 1],
                  rows[r], presses)
        if keep:
            series[r, :, :n_valid[r]] = out[:, :n_valid[r]]
            series[r, :, n_valid[r]:] = np.nan  # after a divergence: no data, not zeros


@dataclass
class BatchResult:
    rows: np.ndarray            # (R, row_length): `telepass.metrics.summary.summarise` rows
    n_valid: np.ndarray         # (R,) samples computed before a divergence (or all)
    series: np.ndarray | None   # (R, signals, samples) when kept


def _stack_padded(arrays: list[np.ndarray], fill: float = 0.0) -> np.ndarray:
    """Arrays of equal shape but for the last axis, stacked and padded at its end."""
    longest = max(a.shape[-1] for a in arrays)
    stacked = np.full((len(arrays), *arrays[0].shape[:-1], longest), fill)
    for i, a in enumerate(arrays):
        stacked[i, ..., :a.shape[-1]] = a
    return stacked


def _shared(tables: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Each distinct (shared) table once, stacked and padded, and the index of each run's."""
    found: dict[int, int] = {}
    index = np.array([found.setdefault(id(t), len(found)) for t in tables], dtype=np.int64)
    return _stack_padded(list({id(t): t for t in tables}.values())), index


def run_scenarios(runs: list[tuple[Scenario, str | None]],
                  keep_timeseries: bool = False) -> BatchResult:
    """Simulate each (at least one) (scenario, preset) pair; presets as in `simulate`."""
    inputs = [site_inputs(sc, resolve(sc.tdpc, preset)) for sc, preset in runs]
    R = len(inputs)
    (masters, slaves, m_state, s_state, _, _, plants, sp_table, noise, received_f, received_b,
     n_periods, n_sub) = zip(*inputs, strict=True)
    starts = [p.starts for p in plants]
    stiffs = [p.stiffnesses for p in plants]
    present = [t if t is not None else np.zeros((2, 0)) for t in sp_table]
    sp_tables, sp_index = _shared(present)
    sp_width = np.array([t.shape[1] for t in present], dtype=np.int64)
    n_segs = np.array([len(s) for s in starts], dtype=np.int64)
    width = int(n_segs.max())
    pad_starts = _stack_padded(starts, fill=np.inf)  # a start never reached: no segment
    pad_stiffs = _stack_padded(stiffs)
    n_periods_arr = np.array(n_periods, dtype=np.int64)
    noise_arr = _stack_padded(noise)
    rows = np.zeros((R, row_length(width)))
    n_valid = np.zeros(R, dtype=np.int64)
    samples = int(n_periods_arr.max()) + 1
    series = np.zeros((R, N_SIGNALS, samples) if keep_timeseries else (0, 0, 0))
    summary = np.array([summary_parameters(sc) for sc, _ in runs])
    x_d = [sample_table(sc.human.setpoint, float(sc.sample_rate), n + 1)
           for (sc, _), n in zip(runs, n_periods, strict=True)]
    xd_tables, xd_index = _shared(x_d)
    run_batch(np.array([site_row(m) for m in masters]),
              np.array([site_row(s) for s in slaves]),
              np.array([[m.q_prev, s.q_prev] for m, s in zip(m_state, s_state, strict=True)]),
              np.array([[p.master_mass, p.master_damping, p.slave_mass, p.slave_damping]
                        for p in plants]).reshape(R, 4),
              np.array([[p.q_m0, p.q_s0] for p in plants]).reshape(R, 2),
              np.array([p.human for p in plants]).reshape(R, -1), sp_tables, sp_index, sp_width,
              np.array([[p.wall_position, p.wall_damping] for p in plants]).reshape(R, 2),
              pad_starts, pad_stiffs, n_segs, noise_arr,
              _channel_stack(received_f, n_periods_arr), _channel_stack(received_b, n_periods_arr),
              n_periods_arr, np.array(n_sub, dtype=np.int64), summary, xd_tables, xd_index, rows,
              n_valid, series)
    return BatchResult(rows=rows, n_valid=n_valid, series=series if keep_timeseries else None)


def _channel_stack(tables: tuple[np.ndarray, ...], n_periods: np.ndarray) -> np.ndarray:
    """(R, 0) when every run has the ideal channel, else each run's table, an ideal run's
    written out as `arange` (the same packets: bit for bit the ideal channel)."""
    if all(t.shape[0] == 0 for t in tables):
        return np.zeros((len(tables), 0), dtype=np.int64)
    stacked = np.zeros((len(tables), int(n_periods.max()) + 1), dtype=np.int64)
    for r, (table, n) in enumerate(zip(tables, n_periods, strict=True)):
        stacked[r, :n + 1] = table if table.shape[0] else np.arange(n + 1)
    return stacked
