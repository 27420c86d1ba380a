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


INJECTOR = r"""
import os, socket, sys
sys.path[:0] = [{src!r}]
from telepass.realtime.codec import encode, layout_nd, new_key
ports = [int(p) for p in sys.argv[1:]]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
guess, lay = new_key(), layout_nd(3)
payload = (0.5,) * 9 + (1.0,) * 9 + (400.0,) * 9
sent = 0
for k in range(10_000):
    for port, flags in ((ports[0], 3), (ports[1], 7)):
        d = [encode(flags, k, k, k, payload, (0.0,) * 9, layout=lay),
             encode(flags, k, k, k, payload, (0.0,) * 9, key=guess, layout=lay)][k % 2]
        for data in (d, d[:50], d + os.urandom(3000), bytes(len(d))):
            try:
                s.sendto(data, ("127.0.0.1", port))
                sent += 1
            except OSError:
                pass
print(sent)
"""


def test_a_third_process_cannot_move_the_3dof_actuators():
    import subprocess
    import sys
    from pathlib import Path

    # 6 s: the injector starts once both sites run, and its imports take a few seconds
    sc = load_scenario("paper", {**TILTED, "duration": 6.0, "environment.segments.1.start": 3.0})
    settings = Settings(tdpc="standard", realtime=False, watchdog=30.0, peer_timeout=10.0)
    injector = []
    src = str(Path(__file__).resolve().parents[3] / "src")

    def inject(addresses):
        injector.append(subprocess.Popen(
            [sys.executable, "-c", INJECTOR.format(src=src), str(addresses["master"][1]),
             str(addresses["slave"][1])], stdout=subprocess.PIPE, text=True))

    run = run_loopback(sc, settings, on_ready=inject)
    out, _ = injector[0].communicate(timeout=60)
    assert int(out) > 50_000  # it did send
    timing, _ = report(sc, settings, run)
    # a forged packet held would differ from the genuine one the replay uses for that sample
    assert timing["replay"]["max_abs_difference"] <= 1e-9
    for role in ("master", "slave"):
        counters = timing[role]["receiver"]
        assert 0 < counters["wrong_address"] <= int(out) // 2, counters
        assert all(counters[k] == 0 for k in ("bad_tag", "truncated", "oversized",
                                              "bad_checksum", "wrong_axes")), counters
