"""The result of one run: named arrays (one value per sample), its scenario, options, metrics."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from telepass.kernel import SIGNALS
from telepass.scenario import Scenario
from telepass.tdpc import TdpcOptions

UNITS = {"t": "s", "q_m": "m", "q_s": "m", "v_m": "m/s", "v_s": "m/s", "F_h": "N", "F_m": "N",
         "F_s": "N", "F_e": "N", "F_pas": "N", "F_pas_s": "N", "H": "J", "W_m": "J", "W_s": "J",
         "W_h": "J", "W_e": "J"}

CSV_BLOCK = 65_536  # rows converted to Python objects at once


@dataclass
class Result:
    """Arrays of one run, sample k at t[k] = k / sample_rate.

    q_*, v_*: sampled positions and true velocities; F_h, F_e: human and environment forces at
    t_k; F_m, F_s: controller commands held over [t_k, t_k+1) (the master actuator applies
    F_m + F_pas); F_pas, F_pas_s: modulated damper forces (eq. 16) at the master and, with
    `damper_location = "both"`, at the slave; H: monitored balance after period k;
    W_*: work done on the devices up to t_k by the master/slave actuators, human, environment,
    integrated in the plant independently of the TDPC bookkeeping.
    """

    scenario: Scenario
    tdpc: TdpcOptions
    t: np.ndarray
    q_m: np.ndarray
    q_s: np.ndarray
    v_m: np.ndarray
    v_s: np.ndarray
    F_h: np.ndarray
    F_m: np.ndarray
    F_s: np.ndarray
    F_e: np.ndarray
    F_pas: np.ndarray
    F_pas_s: np.ndarray
    H: np.ndarray
    W_m: np.ndarray
    W_s: np.ndarray
    W_h: np.ndarray
    W_e: np.ndarray
    diverged: bool = False
    metrics: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_kernel(cls, scenario: Scenario, tdpc: TdpcOptions, out: np.ndarray,
                    n_valid: int) -> Result:
        from telepass.metrics import kernel_metrics

        n_total = out.shape[1]
        arrays = {name: out[i, :n_valid].copy() for i, name in enumerate(SIGNALS)}
        t = np.arange(n_valid) / scenario.sample_rate
        return cls(scenario=scenario, tdpc=tdpc, t=t, diverged=n_valid < n_total,
                   metrics=kernel_metrics(scenario, out, n_valid), **arrays)

    def arrays(self) -> dict[str, np.ndarray]:
        """All time series by name, `t` first."""
        return {"t": self.t, **{name: getattr(self, name) for name in SIGNALS}}

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series as CSV with a header row `name [unit]`."""
        path = Path(path)
        arrays = self.arrays()
        with path.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(f"{name} [{UNITS[name]}]" for name in arrays)
            columns = list(arrays.values())
            for start in range(0, len(self.t), CSV_BLOCK):  # Python floats, a block at a time
                block = [c[start:start + CSV_BLOCK] for c in columns]
                writer.writerows(np.column_stack(block).tolist())
        return path

    def plot(self, path: str | Path | None = None):
        """The paper-style figure of this run (positions, forces, H, F_pas); saved if `path`."""
        from telepass.plots import plot_run

        return plot_run(self, path)
