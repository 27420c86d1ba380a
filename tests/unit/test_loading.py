"""Scenario files, built-ins and --set overrides; every bad input is one clear ScenarioError."""


import pytest

import telepass
from telepass.config import loading
from telepass.config.loading import builtin_names, builtin_text

PAPER_TOML = builtin_text("paper")


def test_builtin_paper_is_table_i_and_section_vi():
    sc = telepass.load_scenario("paper")
    # Table I
    assert (sc.master.mass, sc.master.damping) == (0.64, 3.4)
    assert (sc.slave.mass, sc.slave.damping) == (0.61, 11.0)
    assert (sc.controller.kp, sc.controller.kv) == (4000.0, 80.0)
    # Section VI
    assert (sc.controller.position_scale, sc.controller.force_scale) == (0.75, 0.5)
    assert (sc.human.stiffness, sc.human.damping) == (20.0, 4.0)
    assert (sc.human.setpoint.amplitude, sc.human.setpoint.frequency) == (0.4, 0.16)
    assert sc.environment.wall_position == -0.2
    assert [(s.start, s.stiffness) for s in sc.environment.segments] == [(0.0, 450.0),
                                                                         (7.8, 2000.0)]
    assert (sc.duration, sc.sample_rate, sc.tdpc.alpha) == (15.0, 1000.0, 1000.0)


def test_builtins_are_listed():
    assert {"paper", "free-space"} <= set(builtin_names())


def test_load_from_file_and_override(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(PAPER_TOML.replace('name = "paper"', 'name = "mine"'))
    sc = telepass.load_scenario(path, ["controller.kp=3000", "environment.segments.1.stiffness=5e3",
                                       "tdpc.preset=standard"])
    assert sc.name == "mine"
    assert sc.controller.kp == 3000.0
    assert sc.environment.segments[1].stiffness == 5000.0
    assert sc.tdpc.preset == "standard"


def test_dict_overrides():
    sc = telepass.load_scenario("paper", {"tdpc.max_damping": 20.0})
    assert sc.tdpc.max_damping == 20.0


def _file(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


# (document edit, expected key, expected words in the problem)
BAD_FILES = [
    (("[slave]", "[slave]\nmas = 3"), "slave.mas", "did you mean 'mass'"),
    (("[controller]", "[controler]"), "controler", "did you mean 'controller'"),
    (("amplitude = 0.4", 'amplitude = "0.4"'), "human.setpoint.amplitude", "valid number"),
    (("mass = 0.64", "mass = 0.0"), "master.mass", "greater than 0"),
    (("damping = 3.4", "damping = -1.0"), "master.damping", "greater than or equal to 0"),
    (("kp = 4000.0", "kp = nan"), "controller.kp", "finite"),
    (("kv = 80.0", "kv = inf"), "controller.kv", "finite"),
    (("sample_rate = 1000.0", "sample_rate = 0.0"), "sample_rate", "greater than 0"),
    (("duration = 15.0", "duration = -1.0"), "duration", "greater than 0"),
    (("start = 7.8", "start = 0.0"), "environment.segments.1.start", "later than"),
    (("{ start = 0.0, stiffness = 450.0 },", "{ start = -1.0, stiffness = 450.0 },"),
     "environment.segments.0.start", "greater than or equal to 0"),
    (("stiffness = 2000.0", "stiffness = -5.0"), "environment.segments.1.stiffness", ">= 0"),
    (("alpha = 1000.0", "alpha = -1.0"), "tdpc.alpha", "greater than or equal to 0"),
    (("position_scale = 0.75", "position_scale = 0.0"), "controller.position_scale", "than 0"),
    (("force_scale = 0.5", "force_scale = -0.5"), "controller.force_scale", "than 0"),
    (('preset = "extended"', 'preset = "fancy"'), "tdpc.preset", "'extended'"),
    (('type = "position-force"', 'type = "pid"'), "controller.type", "'position-force'"),
    (('type = "sine"', 'type = "square"'), "human.setpoint.type", "unknown type 'square'"),
    (("kv = 80.0", "kv = true"), "controller.kv", "valid number"),
]


@pytest.mark.parametrize(("edit", "key", "words"), BAD_FILES)
def test_bad_file_names_file_key_and_problem(tmp_path, edit, key, words):
    old, new = edit
    assert old in PAPER_TOML
    path = _file(tmp_path, PAPER_TOML.replace(old, new, 1))
    with pytest.raises(telepass.ScenarioError) as info:
        telepass.load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {key}: "), message
    assert words.replace(">= 0", "greater than or equal to 0") in message
    assert "\n" not in message


def test_segments_must_not_be_empty(tmp_path):
    text = PAPER_TOML[: PAPER_TOML.index("segments = [")] + "segments = []\n"
    with pytest.raises(telepass.ScenarioError, match="environment.segments: "):
        telepass.load_scenario(_file(tmp_path, text))


@pytest.mark.parametrize(("arg", "words"), [
    ("no/such/file.toml", "no such file or built-in scenario"),
    ("nonsense", "built-ins: "),
])
def test_missing_scenario(arg, words):
    with pytest.raises(telepass.ScenarioError, match=words):
        telepass.load_scenario(arg)


def test_unreadable_and_malformed(tmp_path):
    with pytest.raises(telepass.ScenarioError, match="cannot read"):
        telepass.load_scenario(tmp_path)
    with pytest.raises(telepass.ScenarioError, match="malformed TOML"):
        telepass.load_scenario(_file(tmp_path, "name = [\n"))


BAD_OVERRIDES = [
    ("controller.kpp=3", "--set: controller.kpp: unknown key (did you mean 'kp'?)"),
    ("controller.kp=abc", "--set: controller.kp: Input should be a valid number"),
    ("controller.kp=[1,", "--set: controller.kp: cannot parse value"),
    ("environment.segments.5.stiffness=1", "--set: environment.segments.5: index out of range"),
    ("environment.segments.x=1", "--set: environment.segments.x: expected a list index"),
    ("controller.kp.x=1", "--set: controller.kp.x: is a value"),
    ("controller.kp", "--set: controller.kp: expected KEY=VALUE"),
    ("master.mass=-1", "--set: master.mass: Input should be greater than 0"),
    ("human.setpoint.type=square", "--set: human.setpoint.type: unknown type"),
]


@pytest.mark.parametrize(("override", "expected"), BAD_OVERRIDES)
def test_bad_override(override, expected):
    with pytest.raises(telepass.ScenarioError) as info:  # the loader, as --set uses it
        loading.load_scenario("paper", [override])
    assert str(info.value).startswith(expected), str(info.value)


def test_scenario_error_is_a_value_error():
    assert issubclass(telepass.ScenarioError, ValueError)
