"""The controller registry (`telepass.controllers.registry`): the built-in types are their
modules, a type defined in the tests (tests/damper_coupling.py, one module) is validated,
simulated and designed with no other edit, and each type's name is written only in its own
module and in the registry."""

import ast
import importlib
import json
import pathlib

import numpy as np
import pytest
from tests import damper_coupling

import telepass
from telepass.analysis.design import design_report
from telepass.controllers import gain_matrix, position_force, registry
from telepass.controllers.gains import gain_matrix as gains_of

# each built-in type's module, found from the registry (a new built-in needs no edit here)
MODULES = tuple(importlib.import_module(registry.get(name).gain_matrix.__module__)
                for name in registry.BUILT_IN)
SRC = pathlib.Path(telepass.__file__).parent
SHORT = {"duration": 0.6, "environment.segments.1.start": 0.3, "human.stiffness": 400.0,
         "human.setpoint": {"type": "constant", "position": -0.3}}
DAMPER = {"controller.type": damper_coupling.NAME}


@pytest.fixture
def damper():
    registry.register(damper_coupling.TYPE)
    yield damper_coupling.TYPE
    registry.unregister(damper_coupling.NAME)


def test_the_built_in_names_are_their_modules():
    assert registry.BUILT_IN == tuple(module.NAME for module in MODULES)
    assert all(registry.get(module.NAME) is module.TYPE for module in MODULES)
    assert len({module.__file__ for module in MODULES}) == len(MODULES)  # one module each
    assert registry.DEFAULT == position_force.NAME
    sc = telepass.load_scenario("paper")
    assert type(sc.controller).model_fields["type"].default == registry.DEFAULT
    # each own key is a [controller] key of the schema, owned by one type
    keys = [key for module in MODULES for key in module.TYPE.keys]
    assert len(keys) == len(set(keys))
    assert set(keys) <= set(type(sc.controller).model_fields)


def test_register_refuses_a_name_taken(damper):
    for kind in (damper, position_force.TYPE):
        with pytest.raises(ValueError, match="already registered"):
            registry.register(kind)
    with pytest.raises(ValueError, match="built in"):
        registry.unregister(position_force.NAME)


def test_the_schema_takes_the_types_from_the_registry(damper):
    sc = telepass.load_scenario("paper", DAMPER)
    assert sc.controller.type == "damper-coupling"
    # [[0, 0, -lam Kv mu, lam Kv, 0, 0], [0, 0, Kv mu, -Kv, 0, 0]], Kv = 80, mu = 0.75, lam = 0.5
    np.testing.assert_array_equal(gains_of(sc.controller), [[0, 0, -30.0, 40.0, 0, 0],
                                                            [0, 0, 60.0, -80.0, 0, 0]])
    with pytest.raises(telepass.ScenarioError, match=r"controller.gains: only for type 'gain-"
                                                     r"matrix' \(this is 'damper-coupling'\)"):
        telepass.load_scenario("paper", {**DAMPER, "controller.gains": [[0.0] * 6] * 2})
    with pytest.raises(telepass.ScenarioError, match=r"controller.type: Input should be "
                                                     r"'position-force', .*'state-space' or "
                                                     r"'damper-coupling' \(got 'pid'\)"):
        telepass.load_scenario("paper", {"controller.type": "pid"})


def test_an_unregistered_type_is_refused():
    with pytest.raises(telepass.ScenarioError, match=r"controller.type: Input should be "
                                                     r"'position-force', .* or 'state-space' "
                                                     r"\(got 'damper-coupling'\)"):
        telepass.load_scenario("paper", DAMPER)


def _as_gain_matrix(sc):
    return telepass.load_scenario(sc, {"controller.type": gain_matrix.NAME,
                                       "controller.gains": gains_of(sc.controller).tolist()})


@pytest.mark.parametrize(("preset", "delay"), [("none", 0.0), ("extended", 0.0),
                                               ("delayed", 0.01)])
def test_a_new_static_type_runs_as_its_gain_matrix_bit_for_bit(damper, preset, delay):
    sc = telepass.load_scenario("paper", {**SHORT, **DAMPER, "channel.delay": delay})
    a, b = telepass.simulate(sc, preset), telepass.simulate(_as_gain_matrix(sc), preset)
    assert np.ptp(a.F_s) > 0.0  # the coupling pushes
    for name in ("q_m", "q_s", "F_m", "F_s", "F_pas", "F_pas_s", "H", "margin_m", "unpaid_s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("model", ["continuous", "sampled"])
def test_a_new_static_type_designs_as_its_gain_matrix_bit_for_bit(damper, model):
    # the mu*lam searches rebuild its master row from lam, the matrix's scale by lam'/lam:
    # equal to the bit at the paper's lam = 0.5
    sc = telepass.load_scenario("paper", DAMPER)
    report = design_report(sc, model=model)
    assert report["model"] == model
    assert json.dumps(report, sort_keys=True) == json.dumps(
        design_report(_as_gain_matrix(sc), model=model), sort_keys=True)


def _string_constants(path: pathlib.Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            yield node.lineno, node.value


def test_each_type_name_is_written_only_in_its_module_and_the_registry():
    # as a literal: the string itself, or quoted in a message or docstring ('x', "x", `x`)
    own = {module.NAME: pathlib.Path(module.__file__) for module in MODULES}
    found = []
    for path in sorted(SRC.rglob("*.py")):
        for line, text in _string_constants(path):
            for name, home in own.items():
                quoted = text == name or any(f"{q}{name}{q}" in text for q in "'\"`")
                if quoted and path not in (home, SRC / "controllers" / "registry.py"):
                    found.append(f"{path.relative_to(SRC)}:{line}: {name}")
    assert found == []
    # the check sees a literal where there is one
    assert any(text == "state-space" for _, text in _string_constants(own["state-space"]))


def test_the_cli_help_lists_the_types():
    from typer.testing import CliRunner

    from telepass.cli.main import app

    result = CliRunner().invoke(app, ["run", "--help"], env={"COLUMNS": "400"})
    assert result.exit_code == 0
    line = next(line for line in result.output.splitlines() if "controller.type is one of" in line)
    assert ", ".join(registry.BUILT_IN) in line
