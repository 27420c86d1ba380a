"""Grid specs: linear, log and list axes; every bad spec is a one-line ScenarioError."""

import pytest

import telepass
from telepass.studies.sweep.grid import check_axes, grid_points, parse_grid, parse_spec


def test_linear_range_includes_both_ends():
    assert parse_spec("controller.kv", "40:80:5") == [40, 50, 60, 70, 80]


def test_integer_ends_of_an_integer_range_stay_integers():
    values = parse_spec("integrator.substeps", "2:8:4")
    assert values == [2, 4, 6, 8] and all(isinstance(v, int) for v in values)


def test_float_range_is_float():
    assert parse_spec("tdpc.alpha", "0.5:1.5:3") == [0.5, 1.0, 1.5]


def test_log_range_is_geometric():
    # 100 * 10^(k/2): 100, 316.23, 1000, 3162.3, 10000
    values = parse_spec("k", "100:10000:5log")
    assert values == pytest.approx([100, 316.227766, 1000, 3162.27766, 10000])


def test_comma_list_parses_toml_values_and_bare_words():
    assert parse_spec("k", "1, 2.5,3e3") == [1, 2.5, 3000.0]
    assert parse_spec("sensors.velocity", "measured,backward-difference") == [
        "measured", "backward-difference"]


def test_points_are_the_cartesian_product_in_c_order():
    points = grid_points({"a": [1, 2], "b": [10, 20, 30]}, ["none", "extended"])
    assert len(points) == 12
    assert points[0] == ({"a": 1, "b": 10}, "none")
    assert points[1] == ({"a": 1, "b": 10}, "extended")
    assert points[2] == ({"a": 1, "b": 20}, "none")
    assert points[-1] == ({"a": 2, "b": 30}, "extended")


@pytest.mark.parametrize(("spec", "message"), [
    ("", "empty value list"),
    ("1:2", "expected start:stop:count"),
    ("1:2:3:4", "expected start:stop:count"),
    ("a:2:3", "start and stop must be numbers"),
    ("1:inf:3", "must be finite"),
    ("1:2:x", "count must be a whole number"),
    ("1:2:0", "count must be a whole number"),
    ("1:2:-3", "count must be a whole number"),
    ("1:2:\u00b2", "count must be a whole number"),  # a superscript two: a digit, not an int
    ("a:b:c", "start and stop must be numbers, got 'a:b:c'"),
    ("0:1:100001", "100001 runs, more than the limit of 100000"),
    ("1:2:1", "count 1 needs start == stop"),
    ("0:10:3log", "a log range needs start and stop > 0"),
    ("1,[2", "a '[' without its ']' in '1,[2'"),
])
def test_bad_specs(spec, message):
    with pytest.raises(telepass.ScenarioError) as err:
        parse_spec("controller.kp", spec)
    assert str(err.value).startswith("--grid: controller.kp: ")
    assert message in str(err.value)


@pytest.mark.parametrize(("items", "message"), [
    (["controller.kp"], "expected KEY=SPEC"),
    (["=1,2"], "expected KEY=SPEC"),
    (["controller.kp=1,2", "controller.kp=3"], "given twice"),
])
def test_bad_grid_items(items, message):
    with pytest.raises(telepass.ScenarioError, match=message):
        parse_grid(items)


@pytest.mark.parametrize(("grid", "presets", "message"), [
    ({"controller.kpp": [1.0]}, ["none"],
     "--grid: controller.kpp: unknown key (did you mean 'kp'?)"),
    ({"controller.kp": [-1.0]}, ["none"], "--grid: controller.kp: Input should be greater"),
    ({"environment.segments.5.stiffness": [1.0]}, ["none"], "index out of range"),
    ({"controller.kp": [1.0, 1.0]}, ["none"], "repeated value"),
    ({"controller.kp": [1.0], "controller.kv": []}, ["none"],
     "--grid: controller.kv: empty value list"),  # a product of no runs
    ({"tdpc.preset": ["none"]}, ["none"], "use --tdpc"),
    ({"controller.kp": [1.0]}, ["extendd"], "--tdpc: unknown preset 'extendd'"),
    ({"controller.kp": [1.0]}, ["none", "none"], "repeated preset"),
    ({"controller.kp": [1, 1.0]}, ["none"], "repeated value 1.0"),  # the same number
    ({"controller.kp": [0.0, -0.0]}, ["none"], "repeated value -0.0"),
    ({"environment.segments.1.stiffness": [1.0], "environment.segments.01.stiffness": [2.0]},
     ["none"], "--grid: environment.segments.01.stiffness: the same field as "
               "environment.segments.1.stiffness, given twice"),
    ({"controller": [1, 2]}, ["none"],
     "--grid: controller: is a table, not a value: grid one of its fields (such as "
     "controller.type)"),
    ({"human.setpoint": [{"type": "constant"}]}, ["none"], "human.setpoint: is a table"),
    ({"environment.segments": [1, 2]}, ["none"],
     "is a list, not a value: grid one of its fields (such as environment.segments.0.start)"),
    ({"controller.kp": list(range(1, 501)), "controller.kv": list(range(1, 201))},
     ["none", "standard"], "--grid: 200000 runs, more than the limit of 100000"),
])
def test_axes_are_checked_against_the_scenario(grid, presets, message):
    base = telepass.load_scenario("paper")
    with pytest.raises(telepass.ScenarioError) as err:
        check_axes(base, grid, presets)
    assert message in str(err.value)


def test_an_index_written_with_a_leading_zero_is_the_same_field():
    base = telepass.load_scenario("paper")
    check_axes(base, {"environment.segments.01.stiffness": [1.0, 2.0]}, ["none"])  # alone: fine
    sc = telepass.load_scenario(base, {"environment.segments.01.stiffness": 1.0})
    assert sc.environment.segments[1].stiffness == 1.0


# Vector keys (issue 24): a value may be a TOML array, whose commas do not split.

def test_vector_values_keep_their_commas():
    assert parse_spec("environment.wall_normal", "[0.6, 0.8, 0],[1, 0, 0]") == [
        [0.6, 0.8, 0], [1, 0, 0]]
    assert parse_spec("controller.position_scale", "[[0, -1], [1, 0]]") == [[[0, -1], [1, 0]]]
    assert parse_spec("controller.kp", "1000, [1000, 2000]") == [1000, [1000, 2000]]
    assert parse_grid(["human.setpoint.direction=[0,1,0],[1,0,0]"]) == {
        "human.setpoint.direction": [[0, 1, 0], [1, 0, 0]]}


@pytest.mark.parametrize(("spec", "message"), [
    ("[1, 0", "--grid: k: a '[' without its ']' in '[1, 0'"),
    ("1, 0]", "--grid: k: a ']' without its '[' in '1, 0]'"),
    ("[1],,[0]", "--grid: k: an empty value in '[1],,[0]'"),
    ("[1, 0] [0, 1]", "--grid: k: cannot parse value '[1, 0] [0, 1]'"),
])
def test_malformed_vectors_are_one_line(spec, message):
    with pytest.raises(telepass.ScenarioError) as err:
        parse_spec("k", spec)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def _with_a_plane():
    return telepass.load_scenario("paper", {"environment.walls": [
        {"type": "plane", "normal": [1.0], "offset": 0.0, "stiffness": 1000.0}]})


def test_a_vector_field_is_gridded_whole():
    # 1-DOF: the plane's normal may point either way; each value makes a valid scenario
    check_axes(_with_a_plane(), {"environment.walls.0.normal": [[1.0], [-1.0]]}, ["none"])
    with pytest.raises(telepass.ScenarioError, match=r"^--grid: environment\.walls\.0\.normal: "
                       r"repeated value \[1\]$"):  # 1 and 1.0 are one normal
        check_axes(_with_a_plane(), {"environment.walls.0.normal": [[1.0], [1]]}, ["none"])
    with pytest.raises(telepass.ScenarioError, match=r"^--grid: environment\.walls\.0\.normal: "
                       r"is a vector: give each value whole as a TOML array \(such as \[1\.0\]\), "
                       r"or grid one component \(such as environment\.walls\.0\.normal\.0\)$"):
        check_axes(_with_a_plane(), {"environment.walls.0.normal": [1.0, 2.0]}, ["none"])


def test_vector_values_are_checked_against_dof_and_the_time_domain():
    base = telepass.load_scenario("paper")
    with pytest.raises(telepass.ScenarioError, match=r"^--grid: controller\.kp: 2 numbers for "
                       r"dof = 1"):
        check_axes(base, {"controller.kp": [[1000.0, 2000.0]]}, ["none"])
    three = telepass.load_scenario("paper", {"dof": 3})
    grid = {"environment.wall_normal": [[1.0, 0.0, 0.0], [0.6, 0.8, 0.0]],
            "controller.kp": [4000.0, [4000.0, 3000.0, 3000.0]]}
    check_axes(three, grid, ["none"], time_domain=False)  # valid scenarios each
    with pytest.raises(telepass.ScenarioError, match=r"^--grid: dof: 3 axes: this command "
                       r"runs 1-DOF scenarios"):  # until the batch path runs n-DOF
        check_axes(three, grid, ["none"])
