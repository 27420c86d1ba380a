"""The searches every design question uses: a criterion's signed margin, and the largest
parameter for which it still holds (brentq on a bracket found by doubling)."""

from __future__ import annotations

import math
from collections.abc import Callable

import scipy.optimize

from telepass.analysis.criteria import Verdict
from telepass.analysis.twoport import Chain, channel_delays
from telepass.config.schema import Scenario
from telepass.controllers.gains import scaled_controller

RTOL = 1e-7  # relative tolerance of every bound (7 digits)


def chain_with_mu_lambda(scenario: Scenario, mu_lambda: float,
                         model: str = "continuous") -> Chain:
    """The scenario's chain with lam set so that mu*lam = mu_lambda (mu kept;
    `telepass.controllers.gains.scaled_controller`)."""
    c = scaled_controller(scenario.controller, mu_lambda / scenario.controller.position_scale)
    return Chain.of(scenario.master, scenario.slave, c, model, scenario.sample_rate,
                    scenario.sensors.velocity, channel_delays(scenario))


def _signed(verdict: Verdict) -> float:
    """Margin that is negative whenever the verdict fails (RHP poles included)."""
    return verdict.margin if verdict.holds else min(verdict.margin, -1e-300)


def search_margin(check: Callable[[bool], Verdict]) -> float:
    """Signed margin of `check(refine)` for a root search: a failing grid point is already a
    proof of failure, so the refinement runs only where the grid passes. Finite: a margin of
    -inf (BEP with a wall on a pole of Z_in) is -1e300, which brentq can interpolate with."""
    coarse = check(False)
    if coarse.margin < 0.0:
        return max(coarse.margin, -1e300)
    return max(_signed(check(True)), -1e300)


def largest_passing(margin: Callable[[float], float], start: float, log: bool = False,
                    limit: float = 1e12) -> float | None:
    """Largest x > 0 with margin(x) >= 0, for a margin that decreases through zero once.

    None when margin(limit) still passes. With `log`, the search runs in log10(x).
    """
    f = (lambda y: margin(10.0**y)) if log else margin
    to_x = (lambda y: 10.0**y) if log else (lambda y: y)
    lo = math.log10(start) if log else start
    step = 1.0 if log else start
    if f(lo) < 0:
        while f(lo) < 0:
            lo = lo - step if log else lo / 2
            if (log and lo < -12) or (not log and lo < start * 1e-12):
                return 0.0
        hi = lo + step if log else lo * 2
    else:
        hi = lo
        while f(hi) >= 0:
            lo, hi = hi, (hi + step if log else hi * 2)
            if to_x(hi) > limit:
                return None if f(math.log10(limit) if log else limit) >= 0 else _root(
                    f, lo, math.log10(limit) if log else limit, to_x)
    return _root(f, lo, hi, to_x)


def _root(f, lo: float, hi: float, to_x) -> float:
    y = scipy.optimize.brentq(f, lo, hi, xtol=RTOL * max(abs(lo), 1e-12), rtol=RTOL)
    return float(to_x(y))
