"""Transparency in `design`: Z_t / Z_e and the Z-width, for both models."""

import numpy as np
import pytest

import telepass
from telepass.analysis.design import design_report
from telepass.analysis.transparency import band, impedance_ratio, transparency_report
from telepass.analysis.twoport import Chain
from telepass.plotting.design import plot_transparency

PAPER = telepass.load_scenario("paper")


def test_low_frequency_ratio_is_the_slave_pd_in_series_with_the_wall():
    # the human feels lam mu (Kp K_e / (Kp + K_e)) / s: |Z_t / Z_e| = 0.375 * 4000 / 6000 = 0.25
    for model in ("continuous", "sampled"):
        r = transparency_report(PAPER, 2000.0, model)
        assert r["ratio_low"] == pytest.approx(0.25, rel=1e-3)
        assert r["ideal_ratio"] == 0.375
        assert r["band_hz"] == [0.1, 500.0]
        # the slave loop's resonance on the wall (about 4 Hz) ends the band
        assert 1.0 < r["bandwidth_hz"] < 5.0


def test_z_width_by_model_and_stiffness():
    cont = transparency_report(PAPER, 2000.0)["z_width"]
    samp = transparency_report(PAPER, 2000.0, "sampled")["z_width"]
    assert 0.3 < cont < 1.0
    assert samp != cont and samp == pytest.approx(cont, rel=0.05)
    assert transparency_report(PAPER, 450.0)["z_width"] < cont
    assert design_report(PAPER, model="sampled")["transparency"]["z_width"] == samp


def test_the_ratio_by_hand():
    # P-F: Z_t = Z_m + lam mu Kp Z_e / (s (Z_cs + Z_e)), Z_cs = M_s s + B_s + Kv + Kp / s
    w = np.array([2 * np.pi * 3.0])
    s = 1j * w
    Z_e = 2000.0 / s
    Z_t = 0.64 * s + 3.4 + 0.375 * 4000.0 * Z_e / (s * (0.61 * s + 91.0 + 4000.0 / s + Z_e))
    np.testing.assert_allclose(impedance_ratio(Chain.from_scenario(PAPER), w, 2000.0),
                               Z_t / Z_e, rtol=1e-12)
    assert band(PAPER)[-1] == pytest.approx(np.pi * 1000.0)


def test_bode_figure(tmp_path):
    plot_transparency(PAPER, 2000.0, tmp_path / "t.png", "sampled")
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
