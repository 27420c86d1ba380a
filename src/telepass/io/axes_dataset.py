"""The per-axis rows of a dof > 1 run as xarray variables on an `axis` dimension (x, y, z).

`Result.to_xarray` keeps the 1-DOF rows as they are (one `time` variable each: vectors as their
component along the wall's normal) and gathers every per-axis row group `q_m_x`, `q_m_y`, ...
(`telepass.sim.signals_nd.axis_names`) into one variable `q_m_axes` of dims (time, axis), the
`axis` coordinate holding the axis names up to `dof`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from telepass.sim.signals_nd import AXES, PER_AXIS_ENERGY, VECTOR, axis_name, meaning, unit

SUFFIX = "_axes"  # `q_m` -> `q_m_axes`


def vector_variables(arrays: Mapping[str, np.ndarray], dof: int) -> dict:
    """{`<name>_axes`: xr.Variable((time, axis))} for every per-axis row group in `arrays`,
    with its `units` and `long_name`."""
    import xarray as xr

    found = {}
    for name in (*VECTOR, *PER_AXIS_ENERGY):
        names = [axis_name(name, i) for i in range(dof)]
        if names[0] not in arrays:
            continue
        values = np.stack([arrays[n] for n in names], axis=1)
        found[name + SUFFIX] = xr.Variable(
            ("time", "axis"), values,
            attrs={"units": unit(names[0]), "long_name": meaning(names[0]).rsplit(",", 1)[0]})
    return found


def axis_coordinate(dof: int) -> list[str]:
    return list(AXES[:dof])


def per_axis_rows(arrays: Mapping[str, np.ndarray], dof: int) -> set[str]:
    """The row names `vector_variables` gathers (left out of the dataset's time variables)."""
    return {axis_name(name, i) for name in (*VECTOR, *PER_AXIS_ENERGY) for i in range(dof)
            if axis_name(name, 0) in arrays}
