"""`sweep.nc` with time series larger than memory: the metrics go in through xarray, then each
signal's variable is filled chunk by chunk from the chunk files (netCDF4), so no more than one
chunk's series is in memory at a time. The file reads back as the in-memory Dataset would.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from telepass.sim.result import UNITS
from telepass.sim.signals import SIGNALS

if TYPE_CHECKING:
    import xarray as xr

Chunks = Iterable[tuple[int, np.ndarray]]  # (flat index of the first point, its series)


def write_netcdf(path: Path, ds: xr.Dataset, chunks: Chunks | None = None) -> None:
    """`ds` as NetCDF-4 at `path`; with `chunks`, also one variable per signal over
    (grid keys..., tdpc, time), written from each chunk's (runs, signals, samples) series."""
    ds.to_netcdf(path, engine="netcdf4")
    if chunks is None:
        return
    import netCDF4

    dims = list(ds["diverged"].dims)
    shape = tuple(ds.sizes[d] for d in dims)
    with netCDF4.Dataset(path, "a") as nc:
        variables = []
        for name in SIGNALS:
            var = nc.createVariable(name, "f8", (*dims, "time"), fill_value=np.nan)
            var.setncattr("units", UNITS[name])
            variables.append(var)
        for start, series in chunks:
            for first, index, count in _rows(start, len(series), shape):
                for i, var in enumerate(variables):
                    var[index] = series[first:first + count, i]


def _rows(start: int, count: int, shape: tuple[int, ...]):
    """Points start .. start + count - 1 in C order of `shape`, as runs along its last axis:
    (offset in the chunk, index of the run, its length)."""
    done = 0
    while done < count:
        position = np.unravel_index(start + done, shape)
        run = min(count - done, shape[-1] - int(position[-1]))
        last = int(position[-1])
        yield done, (*(int(p) for p in position[:-1]), slice(last, last + run)), run
        done += run


def open_series(path: Path, ds: xr.Dataset) -> xr.Dataset:
    """`ds` with the time series of the file at `path`, read lazily."""
    import xarray as xr

    opened = xr.open_dataset(path, engine="netcdf4", cache=False)  # no whole-variable copy
    return ds.assign({name: opened[name].variable for name in SIGNALS})
