"""Reports as objects: `TwoPort` (against python-control's own evaluation), `DesignReport`,
`ComplementarityReport`; their dicts are the commands' JSON without provenance."""

import dataclasses
import json

import control
import numpy as np
import pytest
from typer.testing import CliRunner

import telepass
from telepass.analysis.criteria import llewellyn, omega_grid, raisbeck
from telepass.analysis.design import design_report
from telepass.analysis.twoport import Chain, hybrid
from telepass.cli.main import app
from telepass.io.provenance import header

PAPER = telepass.load_scenario("paper")
STABLE = telepass.load_scenario("paper", {"controller.force_scale": 0.1})  # mu*lam 0.05
DELAYED = telepass.load_scenario("paper", {"channel.forward.delay": 0.005,
                                           "channel.backward.delay": 0.015})
PICK = [0, 57, 180, 311, -1]  # a few frequencies of the grid, both ends included


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.mark.parametrize("scenario", [PAPER, STABLE, DELAYED], ids=["paper", "stable", "delayed"])
@pytest.mark.parametrize("model", ["continuous", "sampled"])
def test_to_control_is_the_hybrid_matrix_as_python_control_evaluates_it(scenario, model):
    tp = telepass.two_port(scenario, model)
    frd = tp.to_control()
    assert isinstance(frd, control.FrequencyResponseData)
    assert (frd.ninputs, frd.noutputs) == (2, 2)
    assert frd.input_labels == ["v_m", "F_e"] and frd.output_labels == ["F_h", "v_s"]
    np.testing.assert_array_equal(frd.omega, tp.omega)
    w = tp.omega[PICK]
    expected = hybrid(Chain.from_scenario(scenario, model), w)  # (n, 2, 2), outputs x inputs
    for k, wk in enumerate(w):  # python-control's three ways of evaluating an FRD
        np.testing.assert_allclose(frd(1j * wk), expected[k], rtol=1e-13)
        np.testing.assert_allclose(frd.eval(wk), expected[k], rtol=1e-13)
    response = frd.frequency_response(w).complex  # (outputs, inputs, n)
    np.testing.assert_allclose(np.moveaxis(response, -1, 0), expected, rtol=1e-13)
    # Llewellyn's eta from the FRD's own entries, written out here, against the TwoPort's
    h11, h12, h21, h22 = response[0, 0], response[0, 1], response[1, 0], response[1, 1]
    eta = (2 * h11.real * h22.real - (h12 * h21).real) / np.abs(h12 * h21)
    np.testing.assert_allclose(tp.eta[PICK], eta, rtol=1e-12, atol=1e-12)
    passive_re = (h11.real >= 0) & (h22.real >= 0)  # the other two of Llewellyn's conditions
    np.testing.assert_array_equal(passive_re, (tp.h[PICK, 0, 0].real >= 0)
                                  & (tp.h[PICK, 1, 1].real >= 0))


def test_llewellyn_and_raisbeck_on_the_grid_agree_with_the_criteria():
    for sc in (PAPER, STABLE):
        chain = Chain.from_scenario(sc)
        tp = telepass.two_port(sc)
        # the criteria refine between grid points and check the poles; on these two chains
        # the grid alone gives the same verdicts
        assert tp.passive == raisbeck(chain).holds
        assert tp.raisbeck_margin.min() >= raisbeck(chain).margin
    stable = telepass.two_port(STABLE)
    assert llewellyn(Chain.from_scenario(STABLE)).holds
    assert stable.eta.min() >= 1.0 - 1e-9 and stable.h[:, 0, 0].real.min() >= 0
    assert telepass.two_port(PAPER).eta.min() < 1.0  # mu*lam 0.375 > 0.1268: not AS


def test_two_port_frequencies_and_arguments():
    chain = Chain.from_scenario(PAPER, "sampled")
    tp = telepass.two_port("paper", model="sampled")
    np.testing.assert_allclose(tp.omega, omega_grid(chain), rtol=1e-15)
    assert tp.h.shape == (len(tp.frequencies), 2, 2) and not tp.h.flags.writeable
    at = telepass.two_port("paper", frequencies=[1.0, 10.0])
    np.testing.assert_array_equal(at.h, hybrid(Chain.from_scenario(PAPER), 2 * np.pi *
                                              np.array([1.0, 10.0])))
    assert at.entry("h12")[1] == at.h[1, 0, 1]
    with pytest.raises(telepass.ScenarioError, match="frequencies: the sampled model holds up"):
        telepass.two_port("paper", "sampled", [10.0, 600.0])
    with pytest.raises(telepass.ScenarioError, match="frequencies: must be one or more"):
        telepass.two_port("paper", frequencies=[0.0])
    with pytest.raises(TypeError, match="frequencies must be a list"):
        telepass.two_port("paper", frequencies="1,2")
    with pytest.raises(telepass.ScenarioError, match="model: must be one of"):
        telepass.two_port("paper", "discrete")


def test_design_report_is_the_json_without_provenance():
    report = telepass.design("paper")
    assert isinstance(report, telepass.DesignReport)
    assert report.to_dict() == design_report(PAPER)
    assert report.bounded_environment["ke_max"] == 2000.0 and report.model == "continuous"
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.model = "sampled"
    res = CliRunner().invoke(app, ["design", "--json"])
    assert res.exit_code == 0, res.output
    printed = json.loads(res.stdout)
    assert list(printed) == [*header(PAPER), *report.to_dict()]
    assert {k: v for k, v in printed.items() if k not in header(PAPER)} == json.loads(
        json.dumps(report.to_dict()))
    tp = report.two_port([2.0])
    assert tp.name == "paper (continuous model)" and tp.h.shape == (1, 2, 2)


def test_report_figures_are_titled_and_labelled_with_units(tmp_path):
    fig = telepass.design("paper").plot(tmp_path / "bound.png")
    assert "Fig. 1" in fig.get_suptitle() and "[N/m]" in fig.axes[0].get_xlabel()
    assert (tmp_path / "bound.png").stat().st_size > 0
    bode = telepass.two_port("paper", "sampled").plot(tmp_path / "bode.png")
    assert len(bode.axes) == 8 and "sampled model" in bode.get_suptitle()
    assert all("[" in ax.get_ylabel() for ax in bode.axes)
    assert all(" = " in ax.get_title() for ax in np.reshape(bode.axes, (4, 2))[::2].flat)
    assert all("[Hz]" in ax.get_xlabel() for ax in bode.axes[-2:])


def test_plot_draws_into_the_callers_axes():
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2)
    assert telepass.design("paper").plot(ax=right) is fig
    assert right.get_title().startswith("paper") and right.get_legend() is not None
    assert not left.lines and not fig.get_suptitle()
    fig, axes = plt.subplots(4, 2)
    assert telepass.two_port("paper").plot(ax=axes) is fig
    assert all(ax.lines for ax in axes.flat)


def test_complementarity_report_dataset_and_figures(tmp_path):
    report = telepass.complementarity("paper", ke=[300.0, 3000.0], mu_lambda="0.2,2")
    assert isinstance(report, telepass.ComplementarityReport)
    d = report.to_dict()
    assert list(d)[:3] == ["scenario", "model", "mu_lambda"] and d["per_ke"] == report.per_ke
    ds = report.to_dataset()
    assert dict(ds.sizes) == {"ke": 2, "preset": 3, "mu_lambda": 2, "bep_ke": len(
        d["map"]["bep_curve"]["ke"])}
    assert ds["ke"].values.tolist() == [300.0, 3000.0]
    assert ds["damper_energy"].sel(preset="extended").values.tolist() == [
        e["presets"]["extended"]["damper_energy"] for e in d["per_ke"]]
    assert ds["map_verdict"].values.tolist() == d["map"]["verdicts"]
    assert ds["contact_felt_stiffness"].attrs["units"] == "N/m"
    ds.to_netcdf(tmp_path / "c.nc")  # attributes a NetCDF file can hold
    fig = report.plot(tmp_path / "map.png")
    assert "without TDPC" in fig.get_suptitle() and "[N/m]" in fig.axes[0].get_xlabel()
    assert report.plot_energy().get_suptitle()
    assert report.summary().startswith("# Complementarity map: paper")
    with pytest.raises(telepass.ScenarioError, match="^ke: values must be numbers > 0"):
        telepass.complementarity("paper", ke=[-1.0, 100.0])
