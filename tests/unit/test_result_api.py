"""Result.plot leaves the user's matplotlib alone and draws into their axes or figure;
Result.to_xarray."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

import telepass
from telepass.config.schema import Scenario


@pytest.fixture(scope="module")
def run():
    return telepass.simulate(telepass.load_scenario("paper", {"duration": 9.0}), "extended")


def test_plot_keeps_the_users_backend_and_pyplot_untouched(tmp_path):
    code = f"""
import sys, matplotlib
matplotlib.use("template")
import telepass
sc = telepass.load_scenario("paper", {{"duration": 1.0, "environment.segments.1.start": 0.5}})
r = telepass.simulate(sc, "extended")
fig = r.plot(r"{tmp_path / 'run.png'}")
r.plot()
print(matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules, type(fig).__name__)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.split() == ["template", "False", "Figure"]
    assert (tmp_path / "run.png").read_bytes()[:4] == b"\x89PNG"


def test_plot_registers_no_pyplot_figure(run):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    run.plot()
    assert plt.get_fignums() == before


def test_plot_draws_into_the_users_axes(run, tmp_path):
    fig = Figure()
    axes = fig.subplots(4, 1, sharex=True)
    assert run.plot(tmp_path / "mine.png", ax=axes) is fig
    q_s = [line for line in axes[0].get_lines() if line.get_label() == "$q_s$ slave"]
    np.testing.assert_array_equal(q_s[0].get_ydata(), run.q_s)
    np.testing.assert_array_equal(axes[3].get_lines()[0].get_ydata(), run.F_pas)
    assert (tmp_path / "mine.png").stat().st_size > 0
    single = Figure().subplots()
    run.plot(ax=single)  # the positions panel alone
    assert {line.get_label() for line in single.get_lines()} >= {"$q_m$ master", "$q_s$ slave"}
    with pytest.raises(ValueError, match="one Axes .* or 4"):
        run.plot(ax=list(Figure().subplots(3, 1)))


def test_plot_draws_into_the_users_figure(run):
    fig = Figure(figsize=(8, 9))
    assert run.plot(fig=fig) is fig
    assert len(fig.axes) == 4 and fig.get_layout_engine() is not None
    assert fig.get_figwidth() == 8  # the user's size is kept


def test_to_xarray_has_time_units_metrics_and_provenance(run, tmp_path):
    ds = run.to_xarray()
    np.testing.assert_array_equal(ds["time"].values, run.t)
    assert ds["time"].attrs["units"] == "s"
    np.testing.assert_array_equal(ds["q_s"].values, run.q_s)
    assert ds["q_s"].attrs["units"] == "m" and ds["H"].attrs["units"] == "J"
    assert set(ds.data_vars) == set(run.arrays()) - {"t"}
    assert json.loads(ds.attrs["metrics"]) == json.loads(json.dumps(run.metrics))
    assert Scenario.model_validate(json.loads(ds.attrs["scenario"])) == run.scenario
    assert ds.attrs["label"] == "extended"
    assert json.loads(ds.attrs["tdpc_options"])["alpha"] == run.tdpc.alpha
    ds.to_netcdf(tmp_path / "run.nc", engine="netcdf4")
    with xr.open_dataset(tmp_path / "run.nc", engine="netcdf4") as back:
        np.testing.assert_array_equal(back["F_pas"].values, run.F_pas)
        assert back.attrs["telepass_version"] == telepass.__version__
