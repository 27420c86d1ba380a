"""The search of `telepass tune`: the whole grid judged at once, refined, ranked, recommended.

1. Every grid point is judged in the frequency domain in stacked numpy calls (frequency x
   points, `telepass.tuning.criteria` and `telepass.tuning.objectives`); infeasible points are
   kept with their margins.
2. Local refinement (`telepass.tuning.refine`): coordinate bisection toward the feasibility
   boundary from the best feasible points.
3. The scenario's own values are judged as `design` judges them (`Judge.exact`).
4. Every point a decision rests on (the recommendation, the Pareto set) is judged again by
   `design`'s own functions before it is chosen, so what is recommended holds when `design`
   checks it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from telepass.analysis.design import check_model, design_stiffness
from telepass.analysis.domain import check_analysable
from telepass.config.loading import value_at
from telepass.config.schema import Scenario
from telepass.errors import ScenarioError
from telepass.tuning import recommend
from telepass.tuning import refine as refinement
from telepass.tuning.grid import SOURCE, check_vary, grid_points
from telepass.tuning.judge import Judge
from telepass.tuning.pareto import front, ranked
from telepass.tuning.records import CRITERIA, OBJECTIVES, TuneResult
from telepass.tuning.refine import BISECTIONS, REFINED_POINTS

# the keys that may be per-axis lists or matrices when dof > 1 (`telepass.controllers.gains_nd`,
# `telepass.config.devices`); the search's stacked criteria take numbers
PER_AXIS_KEYS = ("controller.kp", "controller.kv", "controller.position_scale",
                 "controller.force_scale", "master.mass", "master.damping", "slave.mass",
                 "slave.damping", "master.inertia", "slave.inertia")


def check_scalar_chain(scenario: Scenario) -> None:
    """Refuse, naming the key, a dof > 1 chain with per-axis values: the search judges the
    chain along the wall's normal with numbers (`telepass design` takes per-axis values)."""
    if scenario.dof == 1:
        return
    data = scenario.model_dump()
    for key in PER_AXIS_KEYS:
        site, field = key.split(".")
        value = data[site].get(field)
        if isinstance(value, list):
            raise ScenarioError(f"scenario '{scenario.name}'", key,
                                f"per-axis values ({value}): telepass tune searches a dof > 1 "
                                "chain with one number per key in this version; telepass "
                                "design answers for it along the wall's normal")


def check_names(option: str, names: Sequence[str], allowed: Sequence[str], what: str,
                most: int | None = None) -> None:
    """Refuse (ScenarioError on `option`) a name not `allowed`, one given twice, or (with
    `most`) other than 1 to `most` of them."""
    if most is not None and not 1 <= len(names) <= most:
        raise ScenarioError(option, None, f"give 1 to {most} {what}s (got {len(names)})")
    for name in names:
        if name not in allowed:
            raise ScenarioError(option, None, f"unknown {what} {name!r} (one of "
                                f"{', '.join(allowed)})")
    if len(set(names)) != len(names):
        raise ScenarioError(option, None, f"{what} given twice")


def method_text(points: int, refined: bool) -> str:
    """How the search worked, in one sentence (tune.json's `method`)."""
    text = (f"the {points}-point grid judged in stacked numpy calls over frequency x points "
            "(each criterion's margin refined around its lowest minima as design refines it)")
    if refined:
        text += (f", then coordinate bisection ({BISECTIONS} steps) toward the feasibility "
                 f"boundary from the {REFINED_POINTS} best feasible points of each objective "
                 "along each real axis whose grid neighbour scores better and fails")
    return text + ("; the recommended and Pareto points re-judged by design's own functions "
                   "before they were chosen")


def search(scenario: Scenario, vary: dict[str, list[Any]], requires: Sequence[str],
           objectives: Sequence[str], model: str = "continuous", ke_max: float | None = None,
           refine: bool = True,
           progress: Callable[[int, int], None] | None = None) -> TuneResult:
    """The FD search (see the module): a TuneResult with no verification yet.
    `progress(done, total)` is called as grid points are judged."""
    requires, objectives = tuple(requires), tuple(objectives)
    check_model(model)
    check_names("--require", requires, CRITERIA, "criterion")
    check_names("--objective", objectives, tuple(OBJECTIVES), "objective", most=2)
    check_scalar_chain(scenario)
    ke = design_stiffness(scenario, ke_max)
    check_analysable(scenario, model)
    check_vary(scenario, vary)
    judge = Judge(scenario, model, requires, objectives, ke)
    many = grid_points(vary)
    done = [0]
    if progress:
        progress(0, len(many))

    def tick(n: int) -> None:
        done[0] += n
        if progress:
            progress(done[0], len(many))

    points = judge.points(many, "grid", tick)
    if refine:
        points += refinement.refine(judge, vary, points)
    document = scenario.model_dump()
    points.append(judge.exact({k: value_at(document, k, SOURCE) for k in vary}, "scenario"))
    own = len(points) - 1
    exact = {i for i, p in enumerate(points) if p.source != "grid"}

    def confirmed(i: int) -> bool:
        if i not in exact:
            points[i] = judge.exact(points[i].values, points[i].source)
            exact.add(i)
        return points[i].feasible

    pareto: list[int] = []
    recommended = None
    if len(objectives) == 1:
        name = objectives[0]
        chosen = next((i for i in ranked(points, [i for i, p in enumerate(points)
                                                  if p.feasible], name) if confirmed(i)), None)
        if chosen is not None:
            feasible = [i for i, p in enumerate(points) if p.feasible and i in exact]
            chosen = recommend.best(points, feasible, name, own)
        pareto = [chosen] if chosen is not None else []
    else:
        while True:
            pareto = front(points, objectives)
            if all(confirmed(i) for i in pareto):  # confirms each; a failure reranks
                break
        among = recommend.no_worse(points, pareto, objectives, own) if pareto else []
        chosen = recommend.balanced(points, among, objectives) if pareto else None
    if chosen is not None:
        recommended = {"values": dict(points[chosen].values), "point": chosen,
                       "why": recommend.why(points, chosen, objectives, requires, own, pareto,
                                            among if len(objectives) > 1 else None)}
    return TuneResult(scenario, model, ke, {k: list(v) for k, v in vary.items()}, requires,
                      objectives, method_text(len(many), refine), tuple(points),
                      tuple(pareto), recommended=recommended,
                      least_violated=None if chosen is not None
                      else recommend.least_violated(points))
