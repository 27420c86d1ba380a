"""Design questions: how large may mu*lam be, and for which walls is a design guaranteed?

Each answer is a root of a criterion's margin (brentq on a bracket found by stepping in
log10), so the numeric bounds can be checked against the closed forms of eq. (5) and eq. (6).
A chain the analysis cannot compute with is refused first (`telepass.analysis.domain`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from telepass.analysis.bep import bep
from telepass.analysis.bounds import bep_bound
from telepass.analysis.criteria import Verdict, llewellyn, raisbeck
from telepass.analysis.domain import check_analysable
from telepass.analysis.scalar import brentq
from telepass.analysis.twoport import Chain
from telepass.errors import ScenarioError
from telepass.scenario import Scenario

RTOL = 1e-9  # relative accuracy of every bound
Overrides = Sequence[str] | Mapping[str, Any] | None


def chain_with_mu_lambda(scenario: Scenario, mu_lambda: float) -> Chain:
    """The scenario's chain with lam set so that mu*lam = mu_lambda (mu kept)."""
    c = scenario.controller
    controller = c.model_copy(update={"force_scale": mu_lambda / c.position_scale})
    return Chain.of(scenario.master, scenario.slave, controller)


def _signed(verdict: Verdict) -> float:
    """Margin that is negative whenever the verdict fails (RHP poles included)."""
    if math.isnan(verdict.margin):  # check_analysable keeps this from happening
        raise FloatingPointError("a frequency-domain margin is NaN")
    return verdict.margin if verdict.holds else min(verdict.margin, -1e-300)


def largest_passing(margin: Callable[[float], float], start: float, floor: float = 1e-300,
                    limit: float = 1e12) -> float | None:
    """Largest x in [floor, limit] with margin(x) >= 0, for a margin that passes below some x
    and fails above it. None: margin(limit) still passes; 0.0: margin(floor) already fails.

    The search runs in log10(x): from `start` in steps of 1, 2, 4, ... decades until the sign
    changes, then brentq between the last two points.
    """
    def f(y: float) -> float:
        return margin(10.0**y)

    y, step = math.log10(start), 1.0
    bottom, top = math.log10(floor), math.log10(limit)
    if f(y) >= 0:
        lo = y
        while True:
            hi = min(lo + step, top)
            if f(hi) < 0:
                break
            if hi >= top:
                return None
            lo, step = hi, 2 * step
    else:
        hi = y
        while True:
            lo = max(hi - step, bottom)
            if f(lo) >= 0:
                break
            if lo <= bottom:
                return 0.0
            hi, step = lo, 2 * step
    root = brentq(f, lo, hi, xtol=RTOL / math.log(10.0), rtol=1e-15)
    return float(10.0**root)


def absolute_stability_limit(scenario: Scenario) -> float | None:
    """Largest mu*lam for Llewellyn's absolute stability (numeric; eq. 5 for P-F)."""
    check_analysable(scenario)
    return largest_passing(lambda x: _signed(llewellyn(chain_with_mu_lambda(scenario, x))), 0.1)


def bep_limit(scenario: Scenario, ke_max: float) -> float | None:
    """Largest mu*lam for BEP with springs 0 <= K_e <= ke_max (numeric; eq. 6 for P-F)."""
    check_analysable(scenario)
    return largest_passing(
        lambda x: _signed(bep(chain_with_mu_lambda(scenario, x), ke_max)), 0.1)


def bep_guaranteed_ke_max(scenario: Scenario) -> float | None:
    """Largest K_e_max for which the scenario's mu*lam is BEP-guaranteed; None: every one."""
    check_analysable(scenario)
    chain = Chain.from_scenario(scenario)
    if bep(chain, math.inf).holds:  # a rigid wall passes: so does every spring
        return None
    return largest_passing(lambda k: _signed(bep(chain, k)), 100.0, limit=1e308)


def design_report(scenario: Scenario | str, ke_max: float | None = None,
                  overrides: Overrides = None, ke_max_source: str = "ke_max") -> dict[str, Any]:
    """The frequency-domain design answer of `scenario` (a Scenario, a built-in name or a TOML
    path, with `overrides` as for `load_scenario`): the `telepass design --json` payload.

    `ke_max` (N/m, >= 0) bounds the springs of Bounded Environment Passivity; default: the
    stiffest segment, 0 (free space) for a scenario without a wall. Errors are ScenarioError,
    `ke_max`'s naming `ke_max_source`.
    """
    from telepass.loading import load_scenario

    scenario = load_scenario(scenario, overrides)
    if ke_max is None:
        ke_max = max(seg.stiffness for seg in scenario.environment.segments)
    if isinstance(ke_max, bool) or not isinstance(ke_max, numbers.Real):
        raise TypeError(f"ke_max must be a number of N/m, not {type(ke_max).__name__}")
    if not (ke_max >= 0 and math.isfinite(ke_max)):
        raise ScenarioError(ke_max_source, None,
                            f"must be a finite stiffness >= 0 N/m (got {ke_max})")
    ke_max = float(ke_max)
    check_analysable(scenario)
    c = scenario.controller
    chain = Chain.from_scenario(scenario)
    try:
        verdicts = (raisbeck(chain), llewellyn(chain), bep(chain, ke_max))
        for verdict in verdicts:
            _signed(verdict)
        as_max = absolute_stability_limit(scenario)
        bep_max = bep_limit(scenario, ke_max)
        guaranteed = bep_guaranteed_ke_max(scenario)
    except FloatingPointError:
        raise ScenarioError(f"scenario '{scenario.name}'", None, "the frequency-domain "
                            "analysis does not stay finite with these values") from None
    return {
        "mu_lambda": c.position_scale * c.force_scale,
        "two_port_passive": verdicts[0].holds,
        "absolute_stability": {"mu_lambda_max": as_max, "stable": verdicts[1].holds},
        "bounded_environment": {"ke_max": ke_max, "mu_lambda_max": bep_max,
                                "passive": verdicts[2].holds, "guaranteed_ke_max": guaranteed},
    }


def has_closed_form(scenario: Scenario) -> bool:
    """Whether eq. (6) gives the scenario's BEP bound in closed form (P-F with Kp > 0)."""
    return scenario.controller.type == "position-force" and scenario.controller.kp > 0


def bep_limit_curve(scenario: Scenario, ks: np.ndarray) -> np.ndarray:
    """Largest BEP mu*lam for each K_e_max in `ks`: eq. (6) in closed form for position-force,
    the numeric search (`bep_limit`, NaN where none is found) where no closed form exists."""
    c = scenario.controller
    if has_closed_form(scenario):
        return bep_bound(scenario.slave.mass, scenario.master.damping, scenario.slave.damping,
                         c.kp, c.kv, ks)
    return np.array([bep_limit(scenario, k) or np.nan for k in ks])
