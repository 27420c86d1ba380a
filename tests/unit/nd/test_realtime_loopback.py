"""`telepass loopback` with n axes: two site processes over UDP on 127.0.0.1, version-4
datagrams, replayed through the offline n-DOF kernel; `site` and `excite` stay 1-DOF.

Outcomes are compared, never durations (the machine is shared): a late exchange makes the
run its replay rather than `telepass run`, and the replay is still exact.
"""

import json
import math

import numpy as np
from typer.testing import CliRunner

from telepass.cli.main import app
from telepass.config.loading import load_scenario
from telepass.realtime.codec import layout_nd
from telepass.realtime.loopback import Settings, report, run_loopback
from telepass.sim.simulate import simulate

runner = CliRunner()
# the operator moves along -x (phase pi) onto a wall 2 cm away whose normal is tilted in x-y
TILTED = {"duration": 1.0, "environment.segments.1.start": 0.5, "dof": 3,
          "environment.wall_normal": [0.8, 0.6, 0.0], "environment.wall_position": -0.02,
          "human.setpoint.phase": math.pi}


def test_a_tilted_wall_in_3d_runs_live_and_replays_exactly(tmp_path):
    sc = load_scenario("paper", TILTED)
    settings = Settings(tdpc="extended", realtime=False, watchdog=30.0, peer_timeout=30.0)
    timing, series = report(sc, settings, run_loopback(sc, settings))
    replay = timing["replay"]
    assert isinstance(replay["max_abs_difference"], float)  # one number over axes and forces
    assert replay["max_abs_difference"] == 0.0 and replay["samples"] == sc.n_samples + 1
    assert timing["datagram_bytes"] == layout_nd(3).size(15)  # the window fitted to a frame
    assert timing["packets"]["rejected"] == 0
    # the slave is pushed off the x axis by the tilted wall, and stays in the z = 0 plane
    assert np.abs(series["q_s_y"]).max() > 1e-4 and not series["F_e_z"].any()
    if replay["arrivals_as_predicted"]:  # no late exchange: the undisturbed offline run
        offline = simulate(sc, "extended")
        for name in ("F_s_x", "F_s_y", "F_m_x", "q_s_y"):
            assert np.array_equal(series[name], offline.series[name]), name


def test_the_command_runs_dof_3_and_site_stays_1dof(tmp_path):
    out = tmp_path / "lb"
    result = runner.invoke(app, ["loopback", "paper", "--set", "dof=3", "--duration", "0.3",
                                 "--no-realtime", "--json", "--watchdog", "30",
                                 "--peer-timeout", "30", "--out", str(out)])
    assert result.exit_code == 0, result.output
    timing = json.loads((out / "timing.json").read_text())
    assert timing["replay"]["max_abs_difference"] == 0.0
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert "q_s_z [m]" in header and "F_s_x_replay [N]" in header
    site = runner.invoke(app, ["site", "master", "paper", "--set", "dof=3", "--peer",
                               "127.0.0.1:9", "--key", str(tmp_path / "none.key")])
    assert site.exit_code == 2
    assert "dof" in site.output and len(site.output.strip().splitlines()) == 1
