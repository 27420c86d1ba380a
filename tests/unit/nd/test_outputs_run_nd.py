"""`telepass run` on a dof > 1 scenario: its figures beside the usual one, the per-axis block.

Until the n-DOF kernel lands, the run is a real 1-DOF run embedded along x
(`tests.unit.nd.embedded`), put in place of `simulate`; everything after it is the command's.
"""

import json

import pytest
from tests.unit.nd.embedded import embed
from typer.testing import CliRunner

import telepass.config.dof
import telepass.sim.simulate
from telepass.cli.main import app
from telepass.config.loading import load_scenario

WALLS = "tests/unit/nd/walls_nd.toml"
real_simulate = telepass.sim.simulate.simulate


@pytest.fixture
def embedded(monkeypatch):
    def simulate(sc, preset=None):
        one = real_simulate(load_scenario("paper", ["duration=2"]), preset)
        return embed(one, (1.0, 0.0, 0.0), scenario=sc)

    monkeypatch.setattr(telepass.sim.simulate, "simulate", simulate)
    monkeypatch.setattr(telepass.config.dof, "require_time_domain", lambda sc: None)


def test_run_writes_the_nd_figures_and_prints_the_axes(embedded, tmp_path):
    result = CliRunner().invoke(app, ["run", WALLS, "--set", "duration=2",
                                      "--set", "master.workspace_radius=0.1",
                                      "--out", str(tmp_path)], env={"COLUMNS": "250"})
    assert result.exit_code == 0, result.output
    for name in ("figure-extended.png", "trajectory-extended.png",
                 "normal-forces-extended.png", "port-energy-extended.png",
                 "timeseries-extended.csv", "metrics.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    run = json.loads((tmp_path / "metrics.json").read_text())["runs"]["extended"]
    text = " ".join(result.output.split())
    x = run["axes"]["x"]
    assert f"extended per axis (x/y/z): q_s peak [mm] {1e3 * x['q_s_peak']:.1f} / 0.0 / 0.0" \
        in text
    sphere = run["walls"][0]
    assert (f"environment.walls.0 (sphere): {sphere['verdict']}, {sphere['press_count']} "
            "presses") in text
    # the master's 0.1 m workspace: the operator's stroke goes beyond it, reported
    assert run["device_limits"]["master"]["workspace"]["exceeded"]
    assert "master device exceeds its workspace" in text
