"""`telepass run` on a dof > 1 scenario: its figures beside the usual one, the per-axis block."""

import json

from typer.testing import CliRunner

from telepass.cli.main import app

WALLS = "tests/unit/nd/walls_nd.toml"


def test_run_writes_the_nd_figures_and_prints_the_axes(tmp_path):
    # 2 s: the slave (x up to 0.22 m) reaches the sphere (x from 0.15 m) and presses it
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
    assert sphere["press_count"] >= 1 and sphere["peak_force"] > 0.0
    assert (f"environment.walls.0 (sphere): {sphere['verdict']}, {sphere['press_count']} "
            "presses") in text
    # the master's 0.1 m workspace: the operator's stroke goes beyond it, reported
    assert run["device_limits"]["master"]["workspace"]["exceeded"]
    assert "master device exceeds its workspace" in text
