"""Transparency of the controller types on the paper's devices (README "Controllers"): the
paper scenario (Table I, 15 s, 450 N/m then 2000 N/m walls) without TDPC, and the FD
transparency of `design --json` at the 450 N/m wall. Numbers measured on this commit with
`python -c` over `telepass.simulate` and `transparency_report` (the README table)."""

import pytest

import telepass
from telepass.analysis.transparency import transparency_report

TYPES = {"P-F": {}, "P-P": {"controller.type": "position-position"},
         "4C": {"controller.type": "four-channel"}}


def _metrics(name, preset="none"):
    r = telepass.simulate(telepass.load_scenario("paper", TYPES[name]), preset)
    assert not r.diverged
    return r.metrics["segments"]


@pytest.fixture(scope="module")
def segments():
    return {name: _metrics(name) for name in TYPES}


def test_four_channel_renders_the_scaled_wall(segments):
    # ideal mu lam K_e: 168.75 N/m and 750 N/m. P-F and P-P render the series of the wall and
    # the slave's position loop, mu lam K_e Kp / (K_e + Kp) = 151.7 N/m on the first wall; the
    # force channel C3 = 1/lam of the four-channel default removes the slave loop's compliance
    first = {n: s[0]["contact"]["felt_stiffness"] for n, s in segments.items()}
    second = {n: s[1]["contact"]["felt_stiffness"] for n, s in segments.items()}
    assert first["P-F"] == pytest.approx(151.7, abs=0.1)
    assert first["P-P"] == pytest.approx(152.1, abs=0.1)
    assert first["4C"] == pytest.approx(168.75, rel=0.005)
    assert second["4C"] == pytest.approx(750.0, rel=0.01)
    assert second["P-F"] < 0.7 * 750.0 and second["P-P"] < 0.7 * 750.0


def test_position_and_force_tracking_improve_from_pf_to_pp_to_four_channel(segments):
    pos = {n: s[0]["free"]["position_tracking_rms"] for n, s in segments.items()}
    force = {n: s[1]["contact"]["force_tracking_rms"] for n, s in segments.items()}
    # free space, m: P-F 4.9 mm (the slave's absolute damping Kv v_s lags it), P-P 0.5 mm (its
    # damping is on the velocity difference), 4C 0.1 mm
    assert pos["P-F"] == pytest.approx(4.9e-3, rel=0.05)
    assert pos["P-P"] == pytest.approx(0.5e-3, rel=0.1)
    assert pos["4C"] < 0.2e-3
    # the 2000 N/m wall, N: P-F 2.58 (it bounces), P-P 0.91, 4C 0.65
    assert force["P-F"] == pytest.approx(2.58, rel=0.02)
    assert force["P-P"] == pytest.approx(0.91, rel=0.02)
    assert force["4C"] == pytest.approx(0.65, rel=0.02)
    assert [s[1]["verdict"] for s in segments.values()] == ["bouncing", "stable", "stable"]


@pytest.mark.parametrize("model", ["continuous", "sampled"])
def test_fd_transparency_agrees(model):
    # |Z_t / Z_e| at 0.1 Hz against the ideal lam mu = 0.375: P-F and P-P 0.3365 (near the
    # static series of wall and slave loop, 0.375 Kp / (K_e + Kp) = 0.3371), 4C 0.3746
    ratio = {n: transparency_report(telepass.load_scenario("paper", o), 450.0, model)
             for n, o in TYPES.items()}
    assert ratio["P-F"]["ratio_low"] == pytest.approx(0.375 * 4000 / 4450, rel=3e-3)
    assert ratio["P-P"]["ratio_low"] == pytest.approx(0.375 * 4000 / 4450, rel=3e-3)
    assert ratio["4C"]["ratio_low"] == pytest.approx(0.3746, abs=2e-4)
    # bandwidth of the transmitted impedance, Hz: 1.30 (P-F), 1.41 (P-P), 1.78 (4C)
    assert ratio["P-F"]["bandwidth_hz"] < ratio["P-P"]["bandwidth_hz"] < \
        ratio["4C"]["bandwidth_hz"]


LOW_PASS = {"controller.type": "state-space", "controller.A": [[0.9]],
            "controller.B": [[0, 0, 0, 0, 0, 0.1]], "controller.C": [[0.5], [0]],
            "controller.D": [[0, 0, 0, 0, 0, 0], [3000, -4000, 0, -80, 0, 0]]}
DAMPED = {"controller.type": "gain-matrix",
          "controller.gains": [[0, 0, -5.0, 0, 0, 0.5], [3000, -4000, 0, -80, 0, 0]]}


def test_user_controllers_trade_transparency_as_expected(segments):
    # state-space: P-F with its force feedback low-passed (a = 0.9 per sample, 17 Hz): the
    # same free-space tracking (4.9 mm), but the 2000 N/m wall bounces harder (force error
    # 4.12 N against P-F's 2.58 N): the filter's lag is the delay a passive chain cannot have.
    # gain-matrix: P-F plus 5 Ns/m of damping on the master's own velocity: no bounce on the
    # 2000 N/m wall (force error 1.13 N) at twice the force felt in free space (2.15 N
    # against 1.02 N).
    lp = telepass.simulate(telepass.load_scenario("paper", LOW_PASS), "none").metrics["segments"]
    dm = telepass.simulate(telepass.load_scenario("paper", DAMPED), "none").metrics["segments"]
    pf = segments["P-F"]
    assert lp[0]["free"]["position_tracking_rms"] == pytest.approx(
        pf[0]["free"]["position_tracking_rms"], rel=0.01)
    assert lp[1]["contact"]["force_tracking_rms"] == pytest.approx(4.12, rel=0.02)
    assert [s["verdict"] for s in dm] == ["stable", "stable"]
    assert dm[1]["contact"]["force_tracking_rms"] == pytest.approx(1.13, rel=0.02)
    assert dm[0]["free"]["felt_force_rms"] == pytest.approx(2.15, rel=0.02)
    assert pf[0]["free"]["felt_force_rms"] == pytest.approx(1.02, rel=0.02)
