"""`telepass identify`: harmonic fits and the measured hybrid matrix of the simulated chain."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import telepass
from telepass.analysis.identify import measured_hybrid, phasor, settle_time
from telepass.cli.main import app

PAPER = telepass.load_scenario("paper")


def test_phasor_of_a_known_sinusoid():
    t = np.arange(0.0, 1.0, 1e-3)
    x = 3.0 * np.cos(2 * np.pi * 7.0 * t - 0.4) + 0.25  # X = 3 e^{-0.4j}, with an offset
    assert phasor(t, x, 7.0) == pytest.approx(3.0 * np.exp(-0.4j), abs=1e-12)


def test_h11_is_the_master_impedance_in_both_models():
    # P-F: F_m = lam F_e = 0 with the slave free, so h11 = M_m s + B_m exactly (no sampling
    # in the loop): the measurement must find it whatever the model
    f = np.array([2.0, 20.0])
    h = measured_hybrid(PAPER, f)
    np.testing.assert_allclose(h[:, 0, 0], 0.64 * 2j * np.pi * f + 3.4, rtol=2e-3)


def test_cli_writes_the_report_and_the_figure(tmp_path):
    res = CliRunner().invoke(app, ["identify", "--out", str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    r = json.loads((tmp_path / "identify.json").read_text())
    assert r == json.loads(res.stdout)
    assert r["tdpc"] == "none" and len(r["frequencies"]) == 12
    assert {len(r["measured"][e]["re"]) for e in ("h11", "h12", "h21", "h22")} == {12}
    assert (tmp_path / "identify-bode.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args", [["--wall", "0"], ["--tdpc", "nope"], ["--set", "x=1"]])
def test_cli_bad_input(args):
    res = CliRunner().invoke(app, ["identify", *args])
    assert res.exit_code == 2


def test_identify_report_fields():
    r = telepass.identify(PAPER, frequencies=[5.0, 80.0])
    assert isinstance(r, telepass.IdentifyReport) and set(r.models) == {"continuous", "sampled"}
    assert r.measured.h.shape == (2, 2, 2) and r.frequencies.tolist() == [5.0, 80.0]
    np.testing.assert_array_equal(r.models["sampled"].h, telepass.two_port(
        PAPER, "sampled", [5.0, 80.0]).h)
    # only 5 Hz is below the 50 Hz comparison limit
    for e in r.errors.values():
        assert e.max_relative_error == e.relative_error[0]
    d = r.to_dict()
    assert list(d) == ["tdpc", "wall_stiffness", "channel", "frequencies", "compare_up_to_hz",
                       "measured", "models"]
    assert d["measured"]["h12"]["im"][1] == r.measured.h[1, 0, 1].imag
    assert d["models"]["continuous"]["relative_error"] == r.errors[
        "continuous"].relative_error.tolist()


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"wall": 0.0}, telepass.ScenarioError, "^wall: must be a stiffness"),
    ({"tdpc": "nope"}, telepass.ScenarioError, "^tdpc: unknown preset"),
    ({"frequencies": [-1.0]}, telepass.ScenarioError, "^frequencies: must be"),
    ({"wall": "2000"}, TypeError, "wall must be a number"),
])
def test_identify_api_errors_name_its_parameters(kwargs, error, match):
    with pytest.raises(error, match=match):
        telepass.identify("paper", **kwargs)


def test_settle_time_waits_for_the_slowest_pole():
    # Paper: the slowest pole of the grip experiments is the contact mode at -11.37 1/s, and
    # 17 / 11.37 = 1.495 s < 1.5 s: the 1.5 s floor. With a 20 ms channel delay that mode is at
    # -4.419 1/s (sampled exact poles, grip 1000 N/m, 20 Ns/m, wall 2000 N/m): 17 / 4.419 = 3.85 s.
    assert settle_time(telepass.load_scenario("paper"), 2000.0) == 1.5
    late = telepass.load_scenario("paper", {"channel.delay": 0.02})
    assert settle_time(late, 2000.0) == pytest.approx(17 / 4.419, rel=1e-3)
