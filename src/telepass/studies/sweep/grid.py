"""Sweep grids: `KEY=SPEC` parsing, axes checked against the scenario, points in C order.

SPEC is `start:stop:count` (linear, both ends included), `start:stop:countlog` (log-spaced,
both ends > 0) or a comma list of values (TOML values, bare words as strings); a value may be
a TOML array, whose commas do not split (`[0.6, 0.8, 0],[1, 0, 0]`: two vectors). An axis is
one field, a value (not a table, nor a list unless every value is an array of numbers: a
vector or matrix field given whole, `environment.wall_normal`, or a per-axis key such as
`controller.kp`), given once under one name, with distinct values; a grid holds at most
MAX_POINTS runs, counted before any is made.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from telepass.config.dof import require_time_domain
from telepass.config.loading import canonical_key, load_scenario, parse_value, value_at
from telepass.config.schema import PRESET_NAMES, Scenario
from telepass.errors import ScenarioError

SOURCE = "--grid"
# One sweep point: the overrides that make its scenario, and its TDPC preset.
Point = tuple[dict[str, Any], str]
MAX_POINTS = 100_000  # runs in one grid: ten times the benchmark sweep


def parse_spec(key: str | None, spec: str, source: str = SOURCE) -> list[Any]:
    """The values of one axis; a spec that does not parse is a ScenarioError naming `source`."""
    spec = spec.strip()
    if not spec:
        raise ScenarioError(source, key, "empty value list")
    if ":" in spec and "[" not in spec:
        return _range(key, spec, source)
    return [parse_value(item.strip(), key or source, source)
            for item in _top_level_items(key, spec, source)]


def _top_level_items(key: str | None, spec: str, source: str) -> list[str]:
    """`spec` split at its commas outside brackets: `[0.6, 0.8, 0],[1, 0, 0]` is two values
    (vectors, TOML arrays), `1,2` two numbers as before; unbalanced brackets are refused."""
    items, depth, start = [], 0, 0
    for i, char in enumerate(spec):
        depth += {"[": 1, "]": -1}.get(char, 0)
        if depth < 0:
            raise ScenarioError(source, key, f"a ']' without its '[' in {spec!r} (a vector "
                                f"value is a TOML array such as [0.6, 0.8, 0])")
        if char == "," and depth == 0:
            items.append(spec[start:i])
            start = i + 1
    if depth:
        raise ScenarioError(source, key, f"a '[' without its ']' in {spec!r} (a vector value "
                            f"is a TOML array such as [0.6, 0.8, 0])")
    items.append(spec[start:])
    if any(not item.strip() for item in items):
        raise ScenarioError(source, key, f"an empty value in {spec!r} (values are separated "
                            f"by single commas)")
    return items


def _range(key: str | None, spec: str, source: str) -> list[float] | list[int]:
    parts = spec.split(":")
    if len(parts) != 3:
        raise ScenarioError(source, key, f"expected start:stop:count or start:stop:countlog, "
                            f"got {spec!r}")
    raw_start, raw_stop, raw_count = (p.strip() for p in parts)
    log = raw_count.endswith("log")
    raw_count = raw_count.removesuffix("log")
    try:
        start, stop = float(raw_start), float(raw_stop)
    except ValueError:
        raise ScenarioError(source, key, f"start and stop must be numbers, got {spec!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ScenarioError(source, key, f"start and stop must be finite, got {spec!r}")
    if not (raw_count.isascii() and raw_count.isdigit()) or int(raw_count) < 1:
        raise ScenarioError(source, key, f"count must be a whole number >= 1, got {spec!r}")
    count = int(raw_count)
    check_count(count, source, key)
    if count == 1 and start != stop:
        raise ScenarioError(source, key, f"count 1 needs start == stop, got {spec!r}")
    if log:
        if start <= 0 or stop <= 0:
            raise ScenarioError(source, key, f"a log range needs start and stop > 0, "
                                f"got {spec!r}")
        return np.geomspace(start, stop, count).tolist()
    values = np.linspace(start, stop, count).tolist()
    if raw_start.lstrip("+-").isdigit() and raw_stop.lstrip("+-").isdigit() and all(
            v.is_integer() for v in values):
        return [int(v) for v in values]  # integer fields (integrator.substeps) stay integers
    return values


def parse_grid(items: list[str], source: str = SOURCE) -> dict[str, list[Any]]:
    """`["KEY=SPEC", ...]` -> {key: values}, in the order given; errors name `source`."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        key, sep, spec = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(source, item, "expected KEY=SPEC")
        if key in grid:
            raise ScenarioError(source, key, "given twice")
        grid[key] = parse_spec(key, spec, source)
    return grid


def check_count(runs: int, source: str = SOURCE, key: str | None = None) -> None:
    """Refuse more than MAX_POINTS runs (before their values or points are made)."""
    if runs > MAX_POINTS:
        raise ScenarioError(source, key, f"{runs} runs, more than the limit of {MAX_POINTS}")


def check_axes(base: Scenario, grid: dict[str, list[Any]], presets: list[str],
               source: str = SOURCE, time_domain: bool = True) -> None:
    """Every axis is a distinct field with one or more distinct values that each make a valid
    scenario on their own (`time_domain`: one the 1-DOF kernel runs); presets must exist; the
    grid stays within MAX_POINTS. Errors name `source`."""
    if "tdpc.preset" in grid:
        raise ScenarioError(source, "tdpc.preset", "use --tdpc for the preset axis")
    for key, values in grid.items():  # an empty axis would make a sweep of no runs
        if not values:
            raise ScenarioError(source, key, "empty value list: give at least one value")
    check_count(math.prod(len(v) for v in grid.values()) * len(presets), source)
    document = base.model_dump()
    names: dict[str, str] = {}
    for key, values in grid.items():
        same = names.setdefault(canonical_key(key), key)
        if same != key:
            raise ScenarioError(source, key, f"the same field as {same}, given twice")
        field = value_at(document, key, source)
        if isinstance(field, list) and all(_is_vector(value) for value in values):
            pass  # a vector (or matrix) field given whole: each value is a TOML array
        elif _is_vector(field):
            raise ScenarioError(source, key, f"is a vector: give each value whole as a TOML "
                                f"array (such as {_text(field)}), or grid one component "
                                f"(such as {key}.0)")
        elif isinstance(field, dict | list):
            kind = "table" if isinstance(field, dict) else "list"
            raise ScenarioError(source, key, f"is a {kind}, not a value: grid one of its "
                                f"fields (such as {_leaf_example(key, field)})")
        seen: set[Any] = set()
        for value in values:
            point = load_scenario(base, {key: value}, source)
            if time_domain:  # before any run: `--grid dof=1,3` has points the kernel does not run
                try:
                    require_time_domain(point)
                except ScenarioError as exc:
                    raise ScenarioError(source, exc.key, exc.problem) from None
            made = _hashable(value_at(point.model_dump(), key, source))
            if made in seen:  # as validated: 1 and 1.0, or 0.0 and -0.0, are one value
                raise ScenarioError(source, key, f"repeated value {value!r}")
            seen.add(made)
    for preset in presets:
        if preset not in PRESET_NAMES:
            raise ScenarioError("--tdpc", None, f"unknown preset {preset!r} (presets: "
                                f"{', '.join(PRESET_NAMES)})")
    if len(set(presets)) != len(presets):
        raise ScenarioError("--tdpc", None, "repeated preset")


def axis_coordinate(values: list[Any]) -> np.ndarray:
    """An axis's values as a one-dimensional coordinate: a vector value as its text
    (`[0.6, 0.8, 0.0]`), since NetCDF and CSV coordinates hold one number or string each."""
    if any(isinstance(v, list) for v in values):
        return np.asarray([_text(v) if isinstance(v, list) else repr(v) for v in values])
    return np.asarray(values)


def _is_vector(value: Any) -> bool:
    """A list of numbers, or of lists of numbers (a matrix)."""
    return isinstance(value, list) and bool(value) and all(
        isinstance(v, int | float) and not isinstance(v, bool) or _is_vector(v) for v in value)


def _text(vector: list) -> str:
    """A vector as a grid value is written, `[1.0, 0.0]`."""
    return "[" + ", ".join(_text(v) if isinstance(v, list) else repr(v) for v in vector) + "]"


def _hashable(value: Any) -> Any:
    """`value` with its lists as tuples (a set of the values seen)."""
    return tuple(_hashable(v) for v in value) if isinstance(value, list) else value


def _leaf_example(key: str, node: Any) -> str:
    """The first value under `node` (a table or list at `key`), as a grid key."""
    while isinstance(node, dict | list) and node:
        part, node = next(iter(node.items())) if isinstance(node, dict) else (0, node[0])
        key = f"{key}.{part}"
    return key


def grid_points(grid: dict[str, list[Any]], presets: list[str]) -> list[Point]:
    """The Cartesian product in C order (last axis, the preset, fastest)."""
    keys = list(grid)
    return [(dict(zip(keys, combo[:-1], strict=True)), combo[-1])
            for combo in itertools.product(*grid.values(), presets)]


def check_points(base: Scenario, points: list[Point], source: str = SOURCE) -> None:
    """Every point makes a valid scenario that can be integrated and fits in memory: errors
    before any run."""
    from telepass.sim.simulate import run_substeps

    for overrides, _ in points:
        run_substeps(load_scenario(base, overrides, source))
