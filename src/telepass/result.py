"""The result of one run: named arrays (one value per sample), its scenario, options, metrics."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from telepass.kernel import SIGNALS
from telepass.scenario import Scenario
from telepass.tdpc import TdpcOptions

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.figure import Figure

UNITS = {"t": "s", "q_m": "m", "q_s": "m", "v_m": "m/s", "v_s": "m/s", "F_h": "N", "F_m": "N",
         "F_s": "N", "F_e": "N", "F_pas": "N", "F_pas_s": "N", "H": "J", "W_m": "J", "W_s": "J",
         "W_h": "J", "W_e": "J"}


CSV_BLOCK = 65_536  # rows turned into text at once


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
        """The run in `out` (`run_sites`'s array, SIGNALS x samples): its rows become the
        Result's arrays, without a copy, so `out` must not be reused."""
        from telepass.metrics import kernel_metrics

        n_total = out.shape[1]
        # rows of `out` (C order: each is contiguous), not copies: `out` is the run's own
        arrays = {name: out[i, :n_valid] for i, name in enumerate(SIGNALS)}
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
            csv.writer(fh).writerow(f"{name} [{UNITS[name]}]" for name in arrays)
            for start in range(0, len(self.t), CSV_BLOCK):  # bounded memory for long runs
                # each float as repr() writes it, column by column (the csv module's own text)
                columns = [list(map(repr, a[start:start + CSV_BLOCK].tolist()))
                           for a in arrays.values()]
                fh.write("".join(",".join(row) + "\r\n" for row in zip(*columns, strict=True)))
        return path

    def to_xarray(self) -> xr.Dataset:
        """The run as an xarray Dataset: a `time` coordinate (s), one variable per signal with
        its `units`; attrs: the provenance fields, `label`, `tdpc_options` and `metrics` (the
        RUN dict), as JSON text where a value is not a string or an integer (as `sweep.nc`)."""
        import xarray as xr

        from telepass.provenance import header, netcdf_attrs, tdpc_options

        arrays = self.arrays()
        time = xr.Variable("time", arrays.pop("t"), attrs={"units": UNITS["t"]})
        data = {name: xr.Variable("time", values, attrs={"units": UNITS[name]})
                for name, values in arrays.items()}
        attrs = {"title": f"telepass run of '{self.scenario.name}', TDPC '{self.tdpc.label}'",
                 **header(self.scenario), "label": self.tdpc.label,
                 "tdpc_options": tdpc_options(self.tdpc), "metrics": self.metrics}
        return xr.Dataset(data, coords={"time": time}, attrs=netcdf_attrs(attrs))

    def plot(self, path: str | Path | None = None, *, fig: Figure | None = None,
             ax=None) -> Figure:
        """The paper-style figure of this run (positions, forces, H, F_pas); saved if `path`.

        A matplotlib Figure made without pyplot (your backend stays as it is). `fig`: draw
        into this empty figure; `ax`: into your axes, one per panel (2 without TDPC, 4 with)
        or one Axes for the positions alone.
        """
        from telepass.plots import plot_run

        return plot_run(self, path, fig=fig, ax=ax)
