"""The signals of a run with dof > 1: the 1-DOF table's rows first, then each vector per axis.

A run's `Result` keeps every name of `telepass.sim.signals.TABLE`, so every run-level metric
keeps its name and stays a number for any `dof`:

- a vector signal (`VECTOR`: positions, velocities, forces) is its component along the
  paper wall's normal `environment.wall_normal` (n . q_s: what the 1-DOF metrics of that wall
  read; for the default normal [1, 0, 0] the x axis itself);
- an energy signal is the port's total: under `tdpc.energy = "total"` the one observer's,
  under "per-axis" the sum of the axes' (each axis also has its rows, `PER_AXIS_ENERGY`).

Beside them, `q_m_x`, `q_m_y`, ... : each vector signal per axis (`axis_names`), in the frame
of the scenario (the devices' frame, metres, newtons). Numpy-free, like `signals`.
"""

from __future__ import annotations

from telepass.sim.signals import SIGNALS, TABLE, UNITS

AXES = ("x", "y", "z")
VECTOR = ("q_m", "q_s", "v_m", "v_s", "F_h", "F_m", "F_s", "F_e", "F_pas", "F_pas_s")
# the energies an axis keeps of its own under tdpc.energy = "per-axis"
PER_AXIS_ENERGY = ("H", "E_in_m", "E_out_m", "margin_m", "unpaid_m", "E_in_s", "E_out_s",
                   "margin_s", "unpaid_s", "tank_m", "tank_s")
_MEANING = {name: meaning for name, _, meaning in TABLE}


def axis_name(name: str, axis: int) -> str:
    """`q_m`, 0 -> `q_m_x`."""
    return f"{name}_{AXES[axis]}"


def axis_names(dof: int, per_axis: bool = False) -> tuple[str, ...]:
    """The rows a dof > 1 run writes after `SIGNALS`, in order: every `VECTOR` signal per axis
    (q_m_x, q_m_y, ..., q_s_x, ...), then under per-axis energy every `PER_AXIS_ENERGY` one."""
    names = [axis_name(name, i) for name in VECTOR for i in range(dof)]
    if per_axis:
        names += [axis_name(name, i) for name in PER_AXIS_ENERGY for i in range(dof)]
    return tuple(names)


def signal_names(dof: int, per_axis: bool = False) -> tuple[str, ...]:
    """Every row of a run's output array: `SIGNALS` (1-DOF: nothing more), then `axis_names`."""
    return SIGNALS if dof == 1 else SIGNALS + axis_names(dof, per_axis)


def unit(name: str) -> str:
    """The unit of any signal name, per-axis ones included (`q_m_x`: m)."""
    if name in UNITS:
        return UNITS[name]
    return UNITS[name.rsplit("_", 1)[0]]


def meaning(name: str) -> str:
    """What a signal is, per-axis ones included."""
    if name in _MEANING:
        return _MEANING[name]
    base, axis = name.rsplit("_", 1)
    return f"{_MEANING[base]}, {axis} axis"
