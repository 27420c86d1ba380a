"""--out never overwrites what telepass did not write; failed writes leave no partial files."""

import errno

import pytest
from typer.testing import CliRunner

import telepass
from telepass.cli import app
from telepass.outputs import OutputDir

runner = CliRunner()
SHORT = ["--set", "duration=0.5", "--tdpc", "none"]


def test_run_refuses_a_file_it_did_not_write_and_changes_nothing(tmp_path):
    (tmp_path / "metrics.json").write_text("my notes\n")
    result = runner.invoke(app, ["run", "paper", *SHORT, "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "metrics.json exists and was not written by telepass" in result.stderr
    assert (tmp_path / "metrics.json").read_text() == "my notes\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]


def test_run_overwrites_its_own_outputs_and_leaves_other_files_alone(tmp_path):
    (tmp_path / "notes.txt").write_text("keep\n")
    for _ in range(2):
        result = runner.invoke(app, ["run", "paper", *SHORT, "--out", str(tmp_path)])
        assert result.exit_code == 0, result.output
    assert (tmp_path / "notes.txt").read_text() == "keep\n"
    assert {"metrics.json", "timeseries-none.csv", "figure-none.png"} <= {
        p.name for p in tmp_path.iterdir()}


def test_design_refuses_a_foreign_figure(tmp_path):
    (tmp_path / "design-eta.png").write_bytes(b"not ours")
    result = runner.invoke(app, ["design", "paper", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "design-eta.png exists" in result.stderr
    assert (tmp_path / "design-eta.png").read_bytes() == b"not ours"


def test_an_unwritable_output_directory_is_reported(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = runner.invoke(app, ["run", "paper", *SHORT, "--out", str(blocker / "sub")])
    assert result.exit_code == 1
    assert "cannot write output" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_failed_write_keeps_the_old_file_and_leaves_no_partial_one(tmp_path):
    out = OutputDir(tmp_path).claim(["data.txt"])
    out.write_text("data.txt", "old\n")

    def disk_full(path):
        path.write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        out.write("data.txt", disk_full)
    assert (tmp_path / "data.txt").read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".telepass-outputs.json", "data.txt"]


def test_scenario_files_are_data_not_code(tmp_path):
    # A value that looks like code stays a string; nothing is evaluated or imported.
    path = tmp_path / "s.toml"
    path.write_text((telepass.loading.resources.files("telepass.scenarios") / "paper.toml")
                    .read_text().replace('name = "paper"', 'name = "__import__(\'os\')"'))
    assert telepass.load_scenario(path).name == "__import__('os')"
