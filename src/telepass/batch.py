"""Many runs in one compiled call: the same kernel and metrics as `simulate`, without Python
between runs and without keeping time series unless asked.

Each run is computed by exactly the same compiled `run_kernel` and `summarise` as a single
`simulate` call, on exactly the same inputs, so a run's numbers do not depend on which batch,
thread, process or machine computed it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from telepass.contact import PRESS_FIELDS
from telepass.kernel import SIGNALS, run_kernel
from telepass.metrics import row_length, summarise, summary_parameters
from telepass.scenario import Scenario
from telepass.simulate import kernel_inputs
from telepass.tdpc import resolve

N_SIGNALS = len(SIGNALS)
N_PRESS_FIELDS = len(PRESS_FIELDS)


@njit(cache=True, nogil=True)
def run_batch(dev, q0, human, sp_tables, sp_index, sp_width, wall, starts, stiffs, n_segs, G,
              tdpc, hardware, noise, rates, n_periods, n_sub, velocity, summary, rows, n_valid,
              series):
    """Run r = 0 .. R-1 with the r-th row of every per-run array; metrics into `rows[r]`.

    `sp_tables[sp_index[r], :, :sp_width[r]]` is run r's set-point table (width 0: none, the
    kernel computes the set-point from `human[r]`); segment arrays are padded to the longest
    schedule (`n_segs[r]` entries are used); `noise[r]` is (2, 0) when no run of the batch is
    noisy, else padded with zeros; `summary[r]` = `summary_parameters`. `series` is (R, signals,
    samples) to keep the time series, or (0, 0, 0) not to.
    """
    keep = series.shape[0] > 0
    for r in range(dev.shape[0]):
        n = n_periods[r]
        out = np.zeros((N_SIGNALS, n + 1))
        seg_starts = starts[r, :n_segs[r]]
        args = (dev[r], q0[r], human[r])
        rest = (wall[r], seg_starts, stiffs[r, :n_segs[r]], G[r], tdpc[r], hardware[r],
                noise[r], rates[r], n, n_sub[r], velocity[r], out)
        if sp_width[r] > 0:
            n_valid[r] = run_kernel(*args, sp_tables[sp_index[r], :, :sp_width[r]], *rest)
        else:
            n_valid[r] = run_kernel(*args, None, *rest)
        presses = np.empty(((n + 1) // 2 + 1, N_PRESS_FIELDS))  # press_capacity(n + 1)
        summarise(out, n_valid[r], n + 1, seg_starts, summary[r], rows[r], presses)
        if keep:
            series[r, :, :n_valid[r]] = out[:, :n_valid[r]]
            series[r, :, n_valid[r]:] = np.nan  # after a divergence: no data, not zeros


@dataclass
class BatchResult:
    rows: np.ndarray            # (R, row_length): `telepass.metrics.summarise` rows
    n_valid: np.ndarray         # (R,) samples computed before a divergence (or all)
    series: np.ndarray | None   # (R, signals, samples) when kept


def _stack_padded(arrays: list[np.ndarray], fill: float = 0.0) -> np.ndarray:
    """Arrays of equal shape but for the last axis, stacked and padded at its end."""
    longest = max(a.shape[-1] for a in arrays)
    stacked = np.full((len(arrays), *arrays[0].shape[:-1], longest), fill)
    for i, a in enumerate(arrays):
        stacked[i, ..., :a.shape[-1]] = a
    return stacked


def run_scenarios(runs: list[tuple[Scenario, str | None]],
                  keep_timeseries: bool = False) -> BatchResult:
    """Simulate each (at least one) (scenario, preset) pair; presets as in `simulate`."""
    inputs = [kernel_inputs(sc, resolve(sc.tdpc, preset)) for sc, preset in runs]
    R = len(inputs)
    (dev, q0, human, sp_table, wall, starts, stiffs, G, tdpc, hardware, noise, rates, n_periods,
     n_sub, velocity) = zip(*inputs, strict=True)
    present = [t if t is not None else np.zeros((2, 0)) for t in sp_table]
    tables: dict[int, int] = {}  # each shared table once
    sp_index = np.array([tables.setdefault(id(t), len(tables)) for t in present], dtype=np.int64)
    sp_tables = _stack_padded(list({id(t): t for t in present}.values()))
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
    run_batch(np.array(dev).reshape(R, 4), np.array(q0).reshape(R, 2),
              np.array(human).reshape(R, -1), sp_tables, sp_index, sp_width,
              np.array(wall).reshape(R, 2), pad_starts, pad_stiffs, n_segs,
              np.array(G).reshape(R, 2, 6), np.array(tdpc).reshape(R, -1),
              np.array(hardware).reshape(R, 3), noise_arr, np.array(rates, dtype=np.float64),
              n_periods_arr,
              np.array(n_sub, dtype=np.int64), np.array(velocity, dtype=np.int64), summary, rows,
              n_valid, series)
    return BatchResult(rows=rows, n_valid=n_valid, series=series if keep_timeseries else None)
