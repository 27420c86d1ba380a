"""Which scenarios the time-domain commands run: the set-points and axes each path knows.

`telepass.simulate` and `telepass run` run any `dof` (dof > 1: `telepass.sim.nd`, every
set-point type of `telepass.sim.setpoints_nd`); the 1-DOF kernel (`telepass.sim.loop`) runs
the set-points `KERNEL_SETPOINTS`. The batch path and the real-time sites are 1-DOF in this
version: they refuse a scenario with `dof` > 1 in one line (`require_time_domain`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from telepass.errors import ScenarioError

if TYPE_CHECKING:
    from telepass.config.schema import Scenario

KERNEL_SETPOINTS = ("sine", "constant")


def require_time_domain(scenario: Scenario, n_dof: bool = False) -> None:
    """Raise a `ScenarioError` unless the time-domain kernel runs `scenario`; `n_dof`: the
    caller runs dof > 1 too (`telepass.sim.nd`, any set-point type there)."""
    source = f"scenario '{scenario.name}'"
    if n_dof and scenario.dof > 1:
        return
    if scenario.dof != 1:
        raise ScenarioError(source, "dof", f"{scenario.dof} axes: this command runs 1-DOF "
                            f"scenarios in this version; telepass run, loopback and design "
                            f"take dof > 1")
    kind = scenario.human.setpoint.type
    if kind not in KERNEL_SETPOINTS:
        raise ScenarioError(source, "human.setpoint.type",
                            f"{kind!r}: the time-domain kernel runs the set-points "
                            f"{' and '.join(KERNEL_SETPOINTS)} in this version; telepass "
                            f"design analyses the chain")


# Where further walls (`[[environment.walls]]`) do not run yet, by the word each refusal uses.
WALLS_NOT_IN = {"batch": "batches of runs (sweeps)", "realtime": "the real-time loop"}


def require_paper_wall_only(scenario: Scenario, path: str) -> None:
    """Raise a `ScenarioError` if `scenario` has further walls, which the `path` ("batch" or
    "realtime") does not run yet: before anything is started or written."""
    if scenario.environment.walls:
        raise ScenarioError(f"scenario '{scenario.name}'", "environment.walls",
                            f"further walls are not in {WALLS_NOT_IN[path]} yet")
