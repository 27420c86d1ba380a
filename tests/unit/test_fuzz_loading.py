"""Fuzz the loader: random TOML documents and random --set strings. The only exception that may
ever escape is telepass.ScenarioError (hypothesis; deterministic, 200 examples each in CI)."""

import tomllib

import tomli_w
from hypothesis import given
from hypothesis import strategies as st

import telepass
from telepass.config.loading import builtin_text

PAPER = tomllib.loads(builtin_text("paper"))
KEYS = ["name", "duration", "sample_rate", "master", "slave", "mass", "damping", "controller",
        "type", "kp", "kv", "position_scale", "force_scale", "human", "stiffness", "setpoint",
        "amplitude", "frequency", "environment", "wall_position", "segments", "start", "tdpc",
        "preset", "alpha", "max_damping", "damper_location", "sensors", "velocity", "seed",
        "position_resolution", "force_noise", "actuators", "max_force", "integrator",
        "substeps", "0", "1", "x"]

scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**63, 2**63 - 1),
    st.booleans(), st.text(max_size=12), st.sampled_from(["sine", "constant", "extended", "none",
                                                          "both", "position-force", "measured"]))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(KEYS), inner, max_size=3)),
    max_leaves=8)


def _paths(doc, prefix=()):
    yield prefix
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(
        doc, list) else ()
    for key, value in items:
        yield from _paths(value, (*prefix, key))


@st.composite
def documents(draw):
    """The paper scenario with a few random parts replaced, added or deleted."""
    doc = tomllib.loads(tomli_w.dumps(PAPER))  # a deep copy
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        action = draw(st.sampled_from(["replace", "add", "delete"]))
        if action == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(KEYS))] = draw(values)
        else:
            parent[path[-1]] = draw(values)
    return doc


def _load_or_scenario_error(*args):
    try:
        return telepass.load_scenario(*args)
    except telepass.ScenarioError as exc:
        assert str(exc) and "\n" not in str(exc)
        return None


@given(doc=documents())
def test_random_documents_give_a_scenario_or_a_scenario_error(tmp_path_factory, doc):
    path = tmp_path_factory.mktemp("fuzz") / "s.toml"
    try:
        path.write_text(tomli_w.dumps(doc))
    except (TypeError, ValueError):  # not expressible in TOML (e.g. a list mixing tables)
        return
    _load_or_scenario_error(path)


@given(text=st.text(max_size=200))
def test_random_text_files_give_a_scenario_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "s.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _load_or_scenario_error(path)


setting = st.one_of(
    st.text(max_size=40),
    st.builds(lambda k, v: f"{k}={v}",
              st.lists(st.sampled_from(KEYS), min_size=1, max_size=4).map(".".join),
              st.one_of(st.text(max_size=15), scalars.map(str))))


@given(settings=st.lists(setting, max_size=3))
def test_random_set_strings_give_a_scenario_or_a_scenario_error(settings):
    _load_or_scenario_error("paper", settings)
