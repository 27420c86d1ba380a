"""The result of one run: named arrays (one value per sample), its scenario, options, metrics."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from telepass.config.presets import TdpcOptions
from telepass.config.schema import Scenario
from telepass.sim.signals import SIGNALS, UNITS
from telepass.sim.signals_nd import unit

if TYPE_CHECKING:
    import xarray as xr
    from matplotlib.figure import Figure

CSV_BLOCK = 65_536  # rows turned into text at once


@dataclass
class Result:
    """Arrays of one run, sample k at t[k] = k / sample_rate, one per signal of
    `telepass.sim.signals.TABLE` (which says what each is), read as attributes: `result.q_m`.

    q_*, v_*: true positions and velocities; F_h, F_e: human and environment forces at t_k;
    F_m, F_s: controller commands held over [t_k, t_k+1) (the actuators apply F_m + F_pas and
    F_s + F_pas_s); H: monitored balance after period k; W_*: work done on the devices up to
    t_k by the master/slave actuators, human, environment, integrated in the plant
    independently of the TDPC bookkeeping; E_in_*, E_out_*, margin_*, unpaid_*: each port's
    observer (`telepass.sim.ports`).
    """

    scenario: Scenario
    tdpc: TdpcOptions
    t: np.ndarray
    series: dict[str, np.ndarray]
    diverged: bool = False
    metrics: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(f"{type(self).__name__!r} has no attribute {name!r} (signals: "
                             f"{', '.join(SIGNALS)})")

    @property
    def dof(self) -> int:
        """The run's translational axes (`scenario.dof`; dof > 1 adds `q_m_x` ... to series)."""
        return self.scenario.dof

    @classmethod
    def from_kernel(cls, scenario: Scenario, tdpc: TdpcOptions, out: np.ndarray,
                    n_valid: int, names: tuple[str, ...] = SIGNALS) -> Result:
        """The run in `out` (the kernel's array, one row per name of `names`, SIGNALS first:
        `telepass.sim.signals_nd.signal_names`): its rows become the Result's arrays, without
        a copy, so `out` must not be reused."""
        from telepass.metrics.summary import kernel_metrics

        n_total = out.shape[1]
        # rows of `out` (C order: each is contiguous), not copies: `out` is the run's own
        series = {name: out[i, :n_valid] for i, name in enumerate(names)}
        t = np.arange(n_valid) / scenario.sample_rate
        if scenario.dof == 1:
            metrics = kernel_metrics(scenario, out, n_valid, tdpc.preset)
        else:  # the per-axis, norm and per-wall metrics too
            from telepass.metrics.summary_nd import kernel_metrics_nd

            metrics = kernel_metrics_nd(scenario, out, names, n_valid, tdpc.preset)
        return cls(scenario=scenario, tdpc=tdpc, t=t, series=series,
                   diverged=n_valid < n_total, metrics=metrics)

    def arrays(self) -> dict[str, np.ndarray]:
        """All time series by name, `t` first."""
        return {"t": self.t, **self.series}

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series as CSV with a header row `name [unit]` (dof > 1: every row,
        the per-axis ones `q_m_x`, ... included)."""
        path = Path(path)
        arrays = self.arrays()
        with path.open("w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerow(f"{name} [{unit(name)}]" for name in arrays)
            for start in range(0, len(self.t), CSV_BLOCK):  # bounded memory for long runs
                # each float as repr() writes it, column by column (the csv module's own text)
                columns = [list(map(repr, a[start:start + CSV_BLOCK].tolist()))
                           for a in arrays.values()]
                fh.write("".join(",".join(row) + "\r\n" for row in zip(*columns, strict=True)))
        return path

    def to_xarray(self) -> xr.Dataset:
        """The run as an xarray Dataset: a `time` coordinate (s), one variable per signal with
        its `units`; attrs: the provenance fields, `label`, `tdpc_options` and `metrics` (the
        RUN dict), as JSON text where a value is not a string or an integer (as `sweep.nc`).
        With dof > 1 the per-axis rows are variables `q_m_axes`, ... on dims (time, axis)
        (`telepass.io.axes_dataset`)."""
        import xarray as xr

        from telepass.io.provenance import header, netcdf_attrs, tdpc_options

        arrays = self.arrays()
        time = xr.Variable("time", arrays.pop("t"), attrs={"units": UNITS["t"]})
        coords = {"time": time}
        vectors = {}
        if self.scenario.dof > 1:  # per-axis rows on an `axis` dimension
            from telepass.io.axes_dataset import axis_coordinate, per_axis_rows, vector_variables

            vectors = vector_variables(arrays, self.scenario.dof)
            coords["axis"] = xr.Variable("axis", axis_coordinate(self.scenario.dof))
            for name in per_axis_rows(arrays, self.scenario.dof):
                del arrays[name]
        data = {name: xr.Variable("time", values, attrs={"units": unit(name)})
                for name, values in arrays.items()}
        data.update(vectors)
        attrs = {"title": f"telepass run of '{self.scenario.name}', TDPC '{self.tdpc.label}'",
                 **header(self.scenario), "label": self.tdpc.label,
                 "tdpc_options": tdpc_options(self.tdpc), "metrics": self.metrics}
        return xr.Dataset(data, coords=coords, attrs=netcdf_attrs(attrs))

    def plot(self, path: str | Path | None = None, *, fig: Figure | None = None,
             ax=None) -> Figure:
        """The paper-style figure of this run (positions, forces, H, F_pas); saved if `path`.

        A matplotlib Figure made without pyplot (your backend stays as it is). `fig`: draw
        into this empty figure; `ax`: into your axes, one per panel (2 without TDPC, 4 with)
        or one Axes for the positions alone.
        """
        from telepass.plotting.runs import plot_run

        return plot_run(self, path, fig=fig, ax=ax)
