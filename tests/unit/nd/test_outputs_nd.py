"""Files of a dof > 1 run: every row a CSV column, the per-axis rows on an `axis` dimension."""

import csv

import numpy as np
import pytest
import xarray as xr
from tests.unit.nd.embedded import embed, paper_run

from telepass.sim.signals import SIGNALS
from telepass.sim.signals_nd import axis_names

TILTED = (0.6, 0.8, 0.0)


@pytest.fixture(scope="module")
def tilted():
    return embed(paper_run("duration=2"), TILTED)


def test_csv_has_every_row_with_its_unit(tilted, tmp_path):
    path = tilted.to_csv(tmp_path / "run.csv")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "t [s]" and len(header) == 1 + len(SIGNALS) + len(axis_names(3))
    assert "q_s_y [m]" in header and "F_e_z [N]" in header
    column = header.index("q_s_y [m]")
    # repr of each float, as the 1-DOF writer: read back bit for bit
    values = np.array([float(r[column]) for r in rows[1:]])
    assert np.array_equal(values, tilted.series["q_s_y"])


def test_xarray_axis_dimension_and_netcdf_round_trip(tilted, tmp_path):
    ds = tilted.to_xarray()
    assert ds["q_s_axes"].dims == ("time", "axis")
    assert ds["axis"].values.tolist() == ["x", "y", "z"]
    assert ds["F_e_axes"].attrs["units"] == "N"
    assert np.array_equal(ds["q_s_axes"].sel(axis="y").values, tilted.series["q_s_y"])
    # the 1-DOF rows stay, the per-axis rows live only on the axis dimension
    assert np.array_equal(ds["q_s"].values, tilted.series["q_s"])
    assert "q_s_y" not in ds and set(SIGNALS) <= set(ds.data_vars)
    ds.to_netcdf(tmp_path / "run.nc", engine="netcdf4")
    with xr.open_dataset(tmp_path / "run.nc", engine="netcdf4") as back:
        assert np.array_equal(back["q_m_axes"].values, ds["q_m_axes"].values)
        assert back["axis"].values.tolist() == ["x", "y", "z"]


def test_per_axis_energies_on_the_axis_dimension():
    from telepass.config.loading import load_scenario
    from telepass.plotting.trajectory_nd import plot_port_energy
    from telepass.sim.simulate import simulate

    run = simulate(load_scenario("paper", ["dof=2", "duration=2", "tdpc.energy=per-axis"]))
    ds = run.to_xarray()
    assert ds["margin_m_axes"].dims == ("time", "axis")
    assert ds["axis"].values.tolist() == ["x", "y"]
    assert np.array_equal(ds["margin_m_axes"].sel(axis="x").values, run.series["margin_m_x"])
    labels = [line.get_label() for line in plot_port_energy(run).axes[0].lines]
    assert labels[1:4] == ["observer margin (sum of the axes)", "margin, x axis",
                          "margin, y axis"]
