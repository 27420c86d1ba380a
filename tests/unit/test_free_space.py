"""A scenario without a wall (the `free-space` built-in: one 0 N/m segment, no wall damping):
nothing is in contact, no wall is drawn, and `run` reports it so."""

import json

import pytest
from typer.testing import CliRunner

import telepass
from telepass.cli.main import app


def test_a_scenario_without_a_wall_has_no_contact_and_no_wall_line():
    free = telepass.simulate("free-space")
    assert free.q_s.min() < free.scenario.environment.wall_position  # it moves through it
    (segment,) = free.metrics["segments"]
    assert segment["verdict"] == "no-contact"
    assert segment["contact_episodes"] == segment["press_count"] == 0
    assert segment["contact"]["duration"] == 0.0
    assert segment["free"]["duration"] == pytest.approx(free.scenario.duration, abs=1e-2)
    labels = {line.get_label() for line in free.plot().axes[0].get_lines()}
    assert "wall $q_w$" not in labels
    assert "no wall" in free.plot()._suptitle.get_text()
    paper = telepass.simulate(telepass.load_scenario(
        "paper", {"duration": 3.0, "environment.segments.1.start": 1.5}), "none")
    assert "wall $q_w$" in {line.get_label() for line in paper.plot().axes[0].get_lines()}
    damped = telepass.load_scenario("free-space", {"environment.damping": 5.0})
    assert telepass.simulate(damped).metrics["segments"][0]["contact_episodes"] > 0


def test_run_free_space_reports_no_contact(tmp_path):
    result = CliRunner().invoke(app, ["run", "free-space", "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    (run,) = json.loads(result.stdout)["runs"].values()
    assert [s["verdict"] for s in run["segments"]] == ["no-contact"]
    assert run["segments"][0]["contact_episodes"] == 0
    assert run["segments"][0]["max_penetration"] == 0.0
