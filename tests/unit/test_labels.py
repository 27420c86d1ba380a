"""A run's label names what ran: the preset, plus each [tdpc] key that refines it."""

import csv
import json

import pytest
from typer.testing import CliRunner

import telepass
from telepass.cli.main import app
from telepass.config.loading import builtin_text
from telepass.config.presets import resolve
from telepass.config.schema import PRESET_NAMES, Tdpc

runner = CliRunner()
PAPER_TOML = builtin_text("paper")


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_an_unrefined_preset_is_labelled_by_its_name(preset):
    assert resolve(Tdpc(), preset).label == preset


@pytest.mark.parametrize(("section", "label"), [
    (Tdpc(preset="standard", device_dynamics=True), "standard+device_dynamics=true"),
    (Tdpc(preset="standard", energy_scaling=True, device_dynamics=True),  # fixed order
     "standard+device_dynamics=true+energy_scaling=true"),
    (Tdpc(preset="extended", device_dynamics=False), "extended+device_dynamics=false"),
    (Tdpc(preset="extended", master_dissipation="always", slave_dissipation="never"),
     "extended+master_dissipation=always+slave_dissipation=never"),
    (Tdpc(preset="extended", slave_dissipation="always"), "extended"),  # the preset's own value
    (Tdpc(preset="none", device_dynamics=True, energy_scaling=True), "none"),
])
def test_a_refined_preset_names_each_changed_key(section, label):
    assert resolve(section).label == label


def _refined_scenario(tmp_path):
    path = tmp_path / "refined.toml"
    text = PAPER_TOML.replace("start = 7.8", "start = 0.25")  # inside the short runs below
    path.write_text(text.replace("[tdpc]", "[tdpc]\ndevice_dynamics = true", 1))
    return path


def test_run_uses_the_label_in_metrics_json_file_names_table_and_figure_title(tmp_path):
    path, out = _refined_scenario(tmp_path), tmp_path / "out"
    result = runner.invoke(app, ["run", str(path), "--tdpc", "standard", "--tdpc", "none",
                                 "--set", "duration=1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    label = "standard+device_dynamics=true"
    metrics = json.loads((out / "metrics.json").read_text())
    assert list(metrics["runs"]) == [label, "none"]
    assert metrics["runs"][label]["tdpc_options"]["device_dynamics"] is True
    assert {f"timeseries-{label}.csv", f"figure-{label}.png", "figure-none.png"} <= {
        p.name for p in out.iterdir()}
    assert not (out / "figure-standard.png").exists()
    assert label in result.stdout
    sc = telepass.load_scenario(path, ["duration=1"])
    assert label in telepass.simulate(sc, "standard").plot().get_suptitle()


def test_the_sweep_labels_its_tdpc_coordinate_and_csv_column(tmp_path):
    sc = telepass.load_scenario(_refined_scenario(tmp_path), ["duration=0.5"])
    ds = telepass.sweep(sc, {"controller.kv": [80.0]}, ["standard", "none"], out=tmp_path / "s")
    labels = ["standard+device_dynamics=true", "none"]
    assert list(ds["tdpc"].values) == labels
    with (tmp_path / "s" / "sweep.csv").open() as fh:
        assert [row["tdpc"] for row in csv.DictReader(fh)] == labels
