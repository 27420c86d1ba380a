"""The n-DOF chain reduced to the 1-DOF chain along the wall's normal, for the FD criteria.

With dof > 1 the frequency-domain criteria are the 1-DOF ones along the wall's normal n, with
each device's mass n^T M n and damping n^T B n there (B = diag(damping)). That is exact when n
is an eigenvector of every device's M and B: the normal motion then decouples from the other
axes, which are the chain in free space (the operator is the same on every axis). Isotropic
devices decouple along any normal; per-axis diagonal devices along an axis (or within axes of
equal values). The controller (`telepass.controllers.gains_nd`) must be diagonal in the axes
and n an eigenvector of each of its blocks: per-axis gains may differ, but not between the
axes n has components on; the 1-DOF controller is then the gains of the axis n is most along
(`controller_axis` of the answer; a user gain matrix: its blocks' n^T G n). A device or a
controller that couples the normal with another axis is refused, naming the key, until a
multi-DOF criterion is implemented (Li, Tavakoli and Huang, IEEE TCST 2014, give one for
m-DOF absolute stability).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from telepass.config.devices import SITES, device_axes
from telepass.config.schema import Scenario
from telepass.controllers import registry
from telepass.controllers.gains_nd import (
    SIGNAL_BLOCKS,
    axis_controller,
    block,
    couples,
    gain_matrix_nd,
)
from telepass.controllers.per_axis import PER_AXIS_KEYS, is_matrix, per_axis
from telepass.errors import ScenarioError
from telepass.sim.nd import N_AXES
from telepass.sim.setpoints_nd import default_axis

COUPLING_TOLERANCE = 1e-9  # |M n - (n^T M n) n| relative to the largest entry of M
NO_MULTI_DOF = ("the FD criteria are 1-DOF along the normal in this version, a multi-DOF "
                "criterion (Li, Tavakoli, Huang 2014) is not implemented")


def wall_normal(scenario: Scenario) -> np.ndarray:
    """The unit normal of the scenario's wall, `environment.wall_normal` ([1, 0, 0] truncated
    to `dof` when the scenario has none)."""
    given = getattr(scenario.environment, "wall_normal", None)
    if given is None:
        return default_axis(scenario.dof)
    n = np.asarray(given, dtype=float)
    return n / np.linalg.norm(n)


def tangent_basis(n: np.ndarray) -> np.ndarray:
    """Rows: an orthonormal basis of the directions normal to `n` (Gram-Schmidt on the
    coordinate axes, least aligned with n first), so along an axis they are the others."""
    basis: list[np.ndarray] = []
    for i in np.argsort(np.abs(n), kind="stable"):
        e = np.eye(len(n))[i]
        for b in [n, *basis]:
            e = e - (e @ b) * b
        if np.linalg.norm(e) > 1e-6 and len(basis) < len(n) - 1:
            basis.append(e / np.linalg.norm(e))
    return np.array(basis).reshape(len(n) - 1, len(n))


def _along(matrix: np.ndarray, n: np.ndarray, source: str, key: str) -> float:
    """n^T A n, refused when A n is not along n (A couples the normal with another axis)."""
    An = matrix @ n
    value = float(n @ An)
    off = An - value * n
    if np.abs(off).max() > COUPLING_TOLERANCE * np.abs(matrix).max():
        axis = int(np.argmax(np.abs(off)))
        raise ScenarioError(source, key, f"couples the wall's normal {_text(n)} with axis "
                            f"{'xyz'[axis]} ({key.split('.')[-1]} times the normal has "
                            f"{off[axis]:.4g} across it): {NO_MULTI_DOF}")
    return value


def _controller_along(scenario: Scenario, n: np.ndarray, source: str, controller: dict) -> int:
    """Set `controller` (a dump) to the 1-DOF controller along `n`; return the axis whose
    gains it is. A controller that couples axes is refused naming what couples; per-axis
    gains must be diagonal in the wall's normal frame (n an eigenvector of every block:
    equal gains on the axes n has components on), else refused naming the key."""
    c = scenario.controller
    if registry.of(c).state_space(c) is not None:  # numbers only: the same on every axis
        return int(np.argmax(np.abs(n)))
    what = couples(scenario)
    if what is not None:
        raise ScenarioError(source, what.split()[0], f"{what.split(' ', 1)[1]}: {NO_MULTI_DOF}")
    G = gain_matrix_nd(scenario)
    n3 = np.zeros(N_AXES)
    n3[:len(n)] = n
    for site in range(2):
        for signal in SIGNAL_BLOCKS:
            b = block(G, site, signal)
            along = b @ n3 - (n3 @ b @ n3) * n3
            if np.abs(along).max() > COUPLING_TOLERANCE * max(np.abs(b).max(), 1.0):
                key = _differing_key(c, n, scenario.dof)
                raise ScenarioError(source, key, f"differs between the axes of the wall's "
                                    f"normal {_text(n)} ({('F_m', 'F_s')[site]} on {signal}): "
                                    f"the controller is not diagonal in the wall's normal "
                                    f"frame; {NO_MULTI_DOF}")
    axis = int(np.argmax(np.abs(n)))  # every axis n has components on has the same gains
    if c.gains is not None and len(c.gains) > 2:
        controller["gains"] = [[float(n3 @ block(G, site, signal) @ n3)
                                for signal in SIGNAL_BLOCKS] for site in range(2)]
    one = axis_controller(c, axis, scenario.dof)
    for key in (*PER_AXIS_KEYS, "position_scale"):
        controller[key] = getattr(one, key)
    if is_matrix(c.position_scale):  # diagonal (else refused above): its entry on the axis
        controller["position_scale"] = float(c.position_scale[axis][axis])
    return axis


def _differing_key(c, n: np.ndarray, dof: int) -> str:
    """The per-axis controller key whose values differ on the axes `n` has components on."""
    on = [i for i in range(dof) if abs(n[i]) > COUPLING_TOLERANCE]
    for key in (*PER_AXIS_KEYS, "position_scale"):
        value = getattr(c, key)
        values = [value[i][i] for i in on] if is_matrix(value) else \
            [per_axis(value, dof)[i] for i in on]
        if max(values) != min(values):
            return f"controller.{key}"
    return "controller.gains" if c.gains is not None else "controller.blocks"


def _text(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def along_normal(scenario: Scenario) -> tuple[Scenario, dict[str, Any] | None]:
    """(the 1-DOF scenario along the wall's normal, the `axes` answer of `telepass design`);
    a 1-DOF scenario is returned as it is, with None."""
    if scenario.dof == 1:
        return scenario, None
    source = f"scenario '{scenario.name}'"
    n = wall_normal(scenario)
    data = scenario.model_dump()
    values: dict[str, float] = {}
    for site in SITES:
        axes = device_axes(scenario, site)
        mass_key = "inertia" if getattr(scenario, site).inertia is not None else "mass"
        values[f"{site}.mass"] = _along(axes.inertia, n, source, f"{site}.{mass_key}")
        values[f"{site}.damping"] = _along(np.diag(axes.damping), n, source, f"{site}.damping")
        data[site].update(mass=values[f"{site}.mass"], inertia=None,
                          damping=values[f"{site}.damping"],
                          initial_position=float(axes.initial_position @ n),
                          max_force=None, max_force_norm=None, workspace_box=None,
                          workspace_radius=None, position_resolution=None)
    setpoint = data["human"]["setpoint"]
    if setpoint["type"] in ("sine", "constant"):
        setpoint["direction"] = None
    else:  # the FD criteria do not read the set-point
        data["human"]["setpoint"] = {"type": "constant", "position": 0.0}
    if "wall_normal" in data["environment"]:
        data["environment"]["wall_normal"] = [1.0]
    # further walls: their stiffness along the normal (K_e_max is the stiffest of any wall)
    data["environment"]["walls"] = [
        {key: wall[key] for key in ("stiffness", "segments", "damping") if wall[key] is not None}
        | {"type": "plane", "normal": [1.0], "offset": 0.0}
        for wall in data["environment"].get("walls") or []]
    axis = _controller_along(scenario, n, source, data["controller"])
    data["dof"] = 1
    reduced = Scenario.model_validate(data)
    answer = {"dof": scenario.dof, "normal": n.tolist(), "along_normal": values,
              "controller_axis": "xyz"[axis],
              "tangential": tangent_basis(n).tolist(), "tangential_environment": "free space"}
    return reduced, answer
