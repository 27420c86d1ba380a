"""What `telepass tune` recommends, why, and `recommended.toml`: the scenario with those values.

One objective: the feasible point that scores best (the scenario's own values when they tie
with it). Two: of the Pareto set, the most balanced point, the one whose worse objective is
the farthest along from the set's worst to its best value of that objective (max-min of the
normalised objectives); when the scenario's own values are feasible, only among the Pareto
points no worse than them on either objective (there is one: they are on the set, or a point
of it dominates them), so the recommendation never gives up what the user has. No feasible
point: no recommendation, and the least-violated point (fewest failing criteria, then the
smallest sum of their negative margins).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from telepass.config.schema import Scenario
from telepass.tuning.pareto import better, score
from telepass.tuning.records import OBJECTIVES, TunePoint


def _value(point: TunePoint, name: str) -> str:
    value = point.objectives.get(name)
    unit = OBJECTIVES[name][0]
    return "undefined" if value is None else f"{value:.4g}{'' if unit == '1' else ' ' + unit}"


def best(points: Sequence[TunePoint], candidates: Sequence[int], name: str,
         own: int | None) -> int:
    """The best-scoring candidate on `name`; the own point when none beats it."""
    top = max(candidates, key=lambda i: (score(points[i], name), -i))
    if own is not None and own in candidates and not better(score(points[top], name),
                                                            score(points[own], name)):
        return own
    return top


def no_worse(points: Sequence[TunePoint], front: Sequence[int], names: Sequence[str],
             own: int | None) -> list[int]:
    """The front's points no worse than the feasible own point on any objective (the whole
    front when the own point is infeasible, or none of the front qualifies)."""
    if own is None or not points[own].feasible:
        return list(front)
    kept = [i for i in front if not any(better(score(points[own], n), score(points[i], n))
                                        for n in names)]
    return kept or list(front)


def balanced(points: Sequence[TunePoint], front: Sequence[int], names: Sequence[str]) -> int:
    """The front's point of the largest smallest normalised objective (see the module)."""
    lows = {n: min(score(points[i], n) for i in front) for n in names}
    highs = {n: max(score(points[i], n) for i in front) for n in names}

    def worst_share(i):
        return min((score(points[i], n) - lows[n]) / (highs[n] - lows[n])
                   if highs[n] > lows[n] else 1.0 for n in names)
    return max(front, key=lambda i: (worst_share(i), -i))


def why(points: Sequence[TunePoint], chosen: int, names: Sequence[str],
        requires: Sequence[str], own: int | None, front: Sequence[int],
        among: Sequence[int] | None = None) -> str:
    """The reason for the choice, in one or two sentences; `among`: the front's points it was
    balanced over (`no_worse`), when fewer than the front."""
    p = points[chosen]
    feasible = sum(q.feasible for q in points)
    holds = ", ".join(requires) if requires else "no criterion required"
    if len(names) == 1:
        head = (f"best {names[0]} ({_value(p, names[0])}) of the {feasible} feasible points "
                f"of {len(points)} ({holds})")
    else:
        some = among is not None and len(among) < len(front)
        head = (f"the most balanced of the {len(among)} Pareto points no worse than the "
                f"scenario's own values (of {len(front)}) (" if some else
                f"the most balanced of the {len(front)} Pareto point"
                f"{'' if len(front) == 1 else 's'} ("
                + ", ".join(f"{n} {_value(p, n)}" for n in names) + f"; {holds})")
    if own is None:
        return head + "."
    o = points[own]
    if chosen == own:
        return head + "; the scenario's own values, which nothing feasible beats."
    if not o.feasible:
        fails = ", ".join(n for n, ok in o.criteria.items() if not ok)
        return head + f"; the scenario's own values fail {fails}."
    return head + "; the scenario's own values give " + ", ".join(
        f"{n} {_value(o, n)}" for n in names) + "."


def least_violated(points: Sequence[TunePoint]) -> dict[str, Any]:
    """{"point", "values", "fails", "margins"} of the point closest to feasible."""
    def key(i):
        p = points[i]
        failing = sum(not ok for ok in p.criteria.values())
        return failing, p.violation, i
    i = min(range(len(points)), key=key)
    p = points[i]
    return {"point": i, "values": dict(p.values),
            "fails": [n for n, ok in p.criteria.items() if not ok],
            "margins": {n: p.margins.get(n) for n, ok in p.criteria.items() if not ok}}


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"a scenario holds no {value}")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}"
                                for k, v in value.items()) + " }"
    raise ValueError(f"no TOML form for {type(value).__name__}")


def _toml_key(key: str) -> str:
    return key if key.replace("_", "").replace("-", "").isalnum() else json.dumps(key)


def _tables(data: dict[str, Any], prefix: str, lines: list[str]) -> None:
    """`data`'s values, then its sub-tables as [prefix.name] sections."""
    for key, value in data.items():
        # None: an optional key left unset (a device `model` fills some fields after
        # validation, which model_dump's exclude_none does not see)
        if value is not None and not isinstance(value, dict):
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in data.items():
        if isinstance(value, dict) and value:
            name = f"{prefix}.{_toml_key(key)}" if prefix else _toml_key(key)
            lines += ["", f"[{name}]"]
            _tables(value, name, lines)


def scenario_toml(scenario: Scenario, comment: str = "") -> str:
    """`scenario` as a TOML scenario file (every field but the unset optional ones), runnable by
    `telepass run`; `comment`: lines put on top, each as a # comment."""
    data = scenario.model_dump(mode="json", exclude_none=True)
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    _tables(data, "", lines)
    return "\n".join(lines) + "\n"


def candidates(points: Sequence[TunePoint], recommended: dict[str, Any] | None,
               pareto: Sequence[int], objectives: Sequence[str], count: int) -> list[int]:
    """The `count` points to verify in the time domain, by index: the recommended, the rest
    of the Pareto set, then the best other feasible points of the first objective."""
    order = ([] if recommended is None else [recommended["point"]]) + list(pareto)
    feasible = [i for i, p in enumerate(points) if p.feasible]
    order += sorted(feasible, key=lambda i: (-score(points[i], objectives[0]), i))
    out: list[int] = []
    for i in order:
        if i not in out:
            out.append(i)
    return out[:count]
