"""`telepass tune` as a user meets it: tune.json and recommended.toml, no feasible point,
one-line errors with exit code 2."""

import json

import pytest
from typer.testing import CliRunner

from telepass.analysis.design import design_report
from telepass.cli.main import app
from telepass.config.loading import builtin_names, load_scenario
from telepass.tuning.recommend import scenario_toml

runner = CliRunner()
VARY = ["--vary", "controller.kp=1000:16000:4log", "--vary", "controller.force_scale=0.05:0.6:4"]


def test_tune_writes_tune_json_and_a_runnable_recommended_toml(tmp_path):
    out = tmp_path / "o"
    result = runner.invoke(app, ["tune", "paper", *VARY, "--require", "bep", "--ke-max", "1000",
                                 "--objective", "z-width", "--verify", "0", "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads((out / "tune.json").read_text())
    assert data["scenario"]["name"] == "paper" and data["command"][:2] == ["telepass", "tune"]
    assert data["requires"] == ["bep"] and data["objectives"] == ["z-width"]
    assert len(data["points"]) >= 16 + 1  # the grid, the refined points, the scenario's own
    assert {p["source"] for p in data["points"]} == {"grid", "refined", "scenario"}
    assert not all(p["feasible"] for p in data["points"])  # infeasible points are kept
    chosen = data["recommended"]["values"]
    assert "recommended:" in result.stdout and "why:" in result.stdout
    sc = load_scenario(str(out / "recommended.toml"))
    assert sc == load_scenario("paper", chosen)
    assert design_report(sc, 1000.0)["bounded_environment"]["passive"]


def test_tune_without_a_feasible_point_says_so_and_exits_0(tmp_path):
    result = runner.invoke(app, ["tune", "paper", "--vary", "controller.kp=1000,2000",
                                 "--require", "sampled", "--verify", "0", "--json",
                                 "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["recommended"] is None and data["pareto"] == []
    assert data["least_violated"]["fails"] == ["sampled"]
    assert not (tmp_path / "recommended.toml").exists()


@pytest.mark.parametrize("args, option", [
    ([], "--vary"),
    (["--vary", "controller.kp=1:2"], "--vary"),
    (["--vary", "controller.nope=1,2"], "--vary"),
    (["--vary", "controller=1,2"], "--vary"),
    (["--vary", "controller.kp=1000,1000"], "--vary"),
    (["--vary", "controller.kp=1000,2000", "--require", "stable"], "--require"),
    (["--vary", "controller.kp=1000,2000", "--require", "bep", "--require", "bep"], "--require"),
    (["--vary", "controller.kp=1000,2000", "--objective", "speed"], "--objective"),
    (["--vary", "controller.kp=1000,2000", "--objective", "z-width", "--objective",
      "bandwidth", "--objective", "felt-stiffness"], "--objective"),
    (["--vary", "controller.kp=1000,2000", "--model", "exact"], "--model"),
    (["--vary", "controller.kp=1000,2000", "--ke-max", "-5"], "--ke-max"),
    (["--vary", "controller.kp=1000,2000", "--seeds", "0"], "--seeds"),
])
def test_bad_tune_input_is_one_line_naming_the_option(tmp_path, args, option):
    result = runner.invoke(app, ["tune", "paper", *args, "--verify", "0", "--out",
                                 str(tmp_path)])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"telepass: error: {option}"), lines


@pytest.mark.parametrize("name", builtin_names())
def test_scenario_toml_reads_back_as_the_same_scenario(tmp_path, name):
    sc = load_scenario(name, {"controller.kp": 1234.5, "channel.forward.delay": 0.01})
    path = tmp_path / "s.toml"
    path.write_text(scenario_toml(sc, "two\nlines"))
    assert load_scenario(str(path)) == sc


def test_the_readmes_tune_run_is_what_the_command_prints(tmp_path):
    import re
    import shlex
    from pathlib import Path

    readme = (Path(__file__).parents[3] / "README.md").read_text(encoding="utf-8")
    section = readme.split("\n### Choosing gains: telepass tune\n", 1)[1].split("\n### ", 1)[0]
    block = re.search(r"```text\n\$ (.*?)```", section, flags=re.DOTALL).group(1)
    command, _, printed = block.replace("\\\n", " ").partition("\n")
    args = shlex.split(command)
    assert args[0] == "telepass"
    result = runner.invoke(app, [*args[1:], "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    shown = printed.rstrip("\n").splitlines()
    # the table, then the one-page summary (summary.md) and the "written to" line
    assert result.stdout.splitlines()[:len(shown)] == shown
    assert (tmp_path / "summary.md").read_text() in result.stdout


def test_tune_verifies_its_candidates_and_writes_every_output(tmp_path):
    # the paper's P-F over lam only: eq. (5) makes lam <= 0.1268/0.75 = 0.169 absolutely
    # stable, so the recommended lam is one of the grid's small ones; two candidates, the
    # default three grips (the scenario's k_h, b_h times 0.5, 1, 2) x 2 seeds each
    result = runner.invoke(app, ["tune", "paper", "--vary", "controller.force_scale=0.05:0.5:10",
                                 "--require", "absolute-stability", "--verify", "2",
                                 "--seeds", "2", "--no-refine", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    answer = json.loads((tmp_path / "tune.json").read_text())
    assert answer["recommended"]["values"]["controller.force_scale"] <= 0.1268 / 0.75
    assert len(answer["verified"]) == 2
    first = answer["verified"][0]
    assert first["values"] == answer["recommended"]["values"]
    assert first["runs"] == 3 * 2
    assert [o["human.stiffness"] for o in first["operators"]] == [10.0, 20.0, 40.0]
    assert first["seeds"] == [0, 1]
    for name in ("summary.md", "tune-map.png", "tune-pareto.png", "tune-verified.png",
                 "recommended.toml"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert "stable in" in (tmp_path / "summary.md").read_text()


def test_a_bad_tdpc_for_the_verification_costs_no_search(tmp_path):
    result = runner.invoke(app, ["tune", "paper", "--vary", "controller.force_scale=0.1,0.2",
                                 "--tdpc", "nonesuch", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "--tdpc" in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "tune.json").exists()


def test_the_api_verifies_as_the_command_does(tmp_path):
    import telepass

    vary = {"controller.force_scale": "0.05:0.5:10"}
    plain = telepass.tune("paper", vary, requires="absolute-stability", refine=False)
    assert plain.verified == ()
    checked = telepass.tune("paper", vary, requires="absolute-stability", refine=False,
                            verify=1, seeds=2, operators=[{"human.stiffness": 30.0}])
    assert checked.recommended == plain.recommended
    (only,) = checked.verified
    assert only.values == plain.recommended["values"] and only.runs == 2
    result = runner.invoke(app, ["tune", "paper", "--vary", "controller.force_scale=0.05:0.5:10",
                                 "--require", "absolute-stability", "--no-refine", "--verify",
                                 "1", "--seeds", "2", "--operators", "human.stiffness=30",
                                 "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    (cli,) = json.loads((tmp_path / "tune.json").read_text())["verified"]
    assert cli == only.to_dict()


def test_recommended_toml_of_a_device_model_loads(tmp_path):
    """A device `model` leaves some optional keys None after validation; recommended.toml
    wrote none of them (review of issue 24: `no TOML form for NoneType`, nothing written)."""
    out = tmp_path / "o"
    result = runner.invoke(app, ["tune", "paper", "--set", "master.model=omni", "--vary",
                                 "controller.force_scale=0.05:1:3", "--require",
                                 "absolute-stability", "--objective", "z-width", "--verify", "0",
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    text = (out / "recommended.toml").read_text()
    assert "None" not in text and 'model = "omni"' in text
    assert load_scenario(out / "recommended.toml").master.model == "omni"


def test_per_axis_values_on_dof_3_are_refused_in_one_line(tmp_path):
    result = runner.invoke(app, ["tune", "paper", "--set", "dof=3", "--set",
                                 "controller.kp=[4000,3000,3000]", "--vary",
                                 "controller.force_scale=0.05:1:3", "--require",
                                 "absolute-stability", "--objective", "z-width", "--verify", "0",
                                 "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    line = result.output.strip()
    assert "\n" not in line and "controller.kp: per-axis values" in line
    assert not (tmp_path / "o").exists()
