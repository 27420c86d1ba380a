"""Sweeps: equal to single runs, identical on every executor, resumable, divergence recorded."""

import math

import numpy as np
import pytest
import xarray as xr

import telepass
from telepass.executors import DaskExecutor, LocalExecutor
from telepass.metrics import flatten
from telepass.sweeps import chunk_size

# kp = 1e6 diverges without TDPC (see test_simulate); 2 s runs keep the tests short.
GRID = {"controller.kp": [4000.0, 1e6], "environment.segments.1.stiffness": "500:3000:3log"}
PRESETS = ["none", "extended"]


@pytest.fixture(scope="module")
def short():
    return telepass.load_scenario("paper", ["duration=9", "environment.segments.1.start=4.0"])


@pytest.fixture(scope="module")
def reference(short, tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    return telepass.sweep(short, GRID, PRESETS, executor=LocalExecutor(1), out=out), out


def test_every_point_equals_a_single_simulate_run(short, reference):
    ds, _ = reference
    assert ds.sizes == {"controller.kp": 2, "environment.segments.1.stiffness": 3, "tdpc": 2}
    for kp in ds["controller.kp"].values:
        for ke in ds["environment.segments.1.stiffness"].values:
            for preset in PRESETS:
                sc = telepass.load_scenario(short, {"controller.kp": float(kp),
                                                    "environment.segments.1.stiffness": float(ke)})
                expected = flatten(telepass.simulate(sc, preset).metrics)
                presses = [n for n in expected if ".presses." in n]  # not kept by sweeps
                assert set(expected) - set(presses) == set(ds.data_vars)
                expected = {n: v for n, v in expected.items() if n not in presses}
                point = ds.sel({"controller.kp": kp, "environment.segments.1.stiffness": ke,
                                "tdpc": preset})
                for name, value in expected.items():
                    got = point[name].item()
                    if value is None:
                        assert math.isnan(got), name
                    else:
                        assert got == value, name  # bit for bit, not approximately


def test_a_diverging_point_is_recorded_and_does_not_stop_the_sweep(reference):
    ds, _ = reference
    diverged = ds["diverged"].sel(tdpc="none")
    assert diverged.sel({"controller.kp": 1e6}).all()
    assert not diverged.sel({"controller.kp": 4000.0}).any()
    assert (ds["diverged_at"].sel({"controller.kp": 1e6, "tdpc": "none"}) < 9.0).all()
    assert np.isnan(ds["diverged_at"].sel({"controller.kp": 4000.0})).all()


def test_files_hold_one_row_per_point_named_by_the_keys(reference):
    ds, out = reference
    lines = (out / "sweep.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[:3] == ["controller.kp", "environment.segments.1.stiffness", "tdpc"]
    assert {"damper_energy", "diverged", "segments.1.contact_episodes",
            "segments.0.free.damper_force_rms"} <= set(header)
    assert len(lines) == 1 + 12
    first = dict(zip(header, lines[1].split(","), strict=True))
    assert first["controller.kp"] == "4000.0" and first["tdpc"] == "none"
    assert first["diverged"] == "false" and first["diverged_at"] == ""
    with xr.open_dataset(out / "sweep.nc") as back:
        assert back["diverged"].dtype == bool
        xr.testing.assert_identical(back.load(), ds)


def test_executors_agree_bit_for_bit(short, reference, tmp_path):
    ds, out = reference
    two = telepass.sweep(short, GRID, PRESETS, executor=LocalExecutor(2), out=tmp_path / "two")
    xr.testing.assert_identical(two, ds)
    dask = telepass.sweep(short, GRID, PRESETS, executor=DaskExecutor("local:2"),
                          out=tmp_path / "dask")
    xr.testing.assert_identical(dask, ds)
    assert (tmp_path / "dask" / "sweep.csv").read_bytes() == (out / "sweep.csv").read_bytes()


def test_an_interrupted_sweep_resumes_with_one_result_per_point(short, reference, tmp_path):
    ds, _ = reference
    out = tmp_path / "resumed"
    seen = []

    def interrupt_after_two_chunks(done, total):
        seen.append(done)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        telepass.sweep(short, GRID, PRESETS, executor=LocalExecutor(1), out=out,
                       progress=interrupt_after_two_chunks)
    size = chunk_size(12)
    chunks = sorted((out / "chunks").iterdir())
    assert len(chunks) == 2 and not (out / "sweep.nc").exists()
    (out / "chunks" / chunks[0].name).write_bytes(b"truncated")  # a damaged chunk is rerun
    progress = []
    again = telepass.sweep(short, GRID, PRESETS, executor=LocalExecutor(1), out=out,
                           progress=lambda d, n: progress.append(d))
    assert progress[0] == size  # the intact chunk was not run again
    assert progress[-1] == 12
    assert len(list((out / "chunks").iterdir())) == math.ceil(12 / size)
    xr.testing.assert_identical(again, ds)


def test_keep_timeseries_matches_simulate_and_marks_missing_data(short, tmp_path):
    grid = {"controller.kp": [4000.0, 1e6]}
    ds = telepass.sweep(short, grid, ["none"], keep_timeseries=True, out=tmp_path / "ts")
    ok = telepass.simulate(telepass.load_scenario(short, {"controller.kp": 4000.0}), "none")
    np.testing.assert_array_equal(ds["q_s"].sel({"controller.kp": 4000.0, "tdpc": "none"}), ok.q_s)
    bad = ds["q_s"].sel({"controller.kp": 1e6, "tdpc": "none"}).values
    assert np.isnan(bad[-1]) and np.isfinite(bad[0])
    assert ds["time"].values[1] == pytest.approx(1e-3)


def test_a_directory_with_another_sweep_is_refused(short, reference):
    _, out = reference
    with pytest.raises(telepass.ScenarioError, match="holds a different sweep"):
        telepass.sweep(short, {"controller.kp": [3000.0]}, PRESETS, out=out)


def test_files_telepass_did_not_write_are_not_overwritten(short, tmp_path):
    (tmp_path / "sweep.csv").write_text("my data\n")
    with pytest.raises(telepass.ScenarioError, match="was not written by telepass"):
        telepass.sweep(short, {"controller.kp": [3000.0]}, ["none"], out=tmp_path)
    assert (tmp_path / "sweep.csv").read_text() == "my data\n"


def test_keep_timeseries_refuses_a_swept_duration(short):
    with pytest.raises(telepass.ScenarioError, match="^keep_timeseries: "):
        telepass.sweep(short, {"duration": [1.0, 2.0]}, ["none"], keep_timeseries=True)
