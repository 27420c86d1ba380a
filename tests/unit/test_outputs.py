"""--out never overwrites what telepass did not write; failed writes leave no partial files."""

import errno
import json

import pytest
from typer.testing import CliRunner

import telepass
from telepass.cli import app
from telepass.outputs import RECORD, OutputDir

runner = CliRunner()
SHORT = ["--set", "duration=0.5", "--set", "environment.segments.1.start=0.25", "--tdpc", "none"]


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
    out = OutputDir(tmp_path, "test").claim(["data.txt"])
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


def _record(directory):
    return json.loads((directory / RECORD).read_text())


def test_a_rerun_removes_its_stale_outputs_and_keeps_other_commands_and_foreign_files(tmp_path):
    (tmp_path / "notes.txt").write_text("keep\n")
    two = ["run", "paper", *SHORT[:4], "--tdpc", "none", "--tdpc", "standard",
           "--out", str(tmp_path)]
    assert runner.invoke(app, two).exit_code == 0
    assert runner.invoke(app, ["design", "paper", "--out", str(tmp_path)]).exit_code == 0
    assert (tmp_path / "figure-standard.png").exists()
    one = runner.invoke(app, ["run", "paper", *SHORT, "--out", str(tmp_path)])
    assert one.exit_code == 0, one.output
    names = {p.name for p in tmp_path.iterdir()}
    assert "figure-standard.png" not in names and "timeseries-standard.csv" not in names
    assert {"figure-none.png", "timeseries-none.csv", "metrics.json", "notes.txt",
            "design-bound.png", "design-re-zin.png", "design-eta.png"} <= names
    record = _record(tmp_path)
    assert record["format"] == "telepass-outputs/2"
    assert record["commands"]["run"] == ["figure-none.png", "metrics.json", "timeseries-none.csv"]
    assert record["commands"]["design"] == ["design-bound.png", "design-eta.png",
                                            "design-re-zin.png"]


def test_a_name_belongs_to_the_command_that_wrote_it_last(tmp_path):
    first, second = OutputDir(tmp_path, "a"), OutputDir(tmp_path, "b")
    first.write_text("shared.txt", "a\n")
    first.finish()
    second.write_text("shared.txt", "b\n")
    second.finish()
    OutputDir(tmp_path, "a").finish()  # "a" writes nothing now: shared.txt is not its any more
    assert (tmp_path / "shared.txt").read_text() == "b\n"
    assert _record(tmp_path)["commands"] == {"b": ["shared.txt"]}


def test_a_previous_release_record_is_read_and_upgraded(tmp_path):
    (tmp_path / RECORD).write_text(json.dumps(["metrics.json", "figure-old.png"]))
    (tmp_path / "metrics.json").write_text("{}")
    (tmp_path / "figure-old.png").write_bytes(b"old")
    result = runner.invoke(app, ["run", "paper", *SHORT, "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output  # metrics.json is known to be telepass's
    assert (tmp_path / "figure-old.png").read_bytes() == b"old"  # whose? unknown: kept
    record = _record(tmp_path)
    assert record["format"] == "telepass-outputs/2"
    assert record["unattributed"] == ["figure-old.png"]
    assert "metrics.json" in record["commands"]["run"]


def test_stale_removal_touches_only_plain_recorded_regular_files_of_this_command(tmp_path):
    outside = tmp_path / "outside.txt"
    directory = tmp_path / "d"
    (directory / "sub").mkdir(parents=True)
    (directory / "folder").mkdir()
    for name in ("old.txt", "sub/x.txt", "shared.txt", "target.txt"):
        (directory / name).write_text(name)
    outside.write_text("outside")
    (directory / "link.txt").symlink_to(directory / "target.txt")
    (directory / RECORD).write_text(json.dumps({"format": "telepass-outputs/2", "commands": {
        "cmd": ["old.txt", "../outside.txt", "sub/x.txt", "link.txt", "folder", "shared.txt",
                "missing.txt", RECORD],
        "other": ["shared.txt"]}}))
    out = OutputDir(directory, "cmd").claim(["new.txt"])
    out.write_text("new.txt", "new\n")
    assert out.finish() == ["old.txt"]
    assert not (directory / "old.txt").exists()
    assert outside.read_text() == "outside"
    assert (directory / "sub" / "x.txt").exists() and (directory / "folder").is_dir()
    assert (directory / "link.txt").is_symlink() and (directory / "target.txt").exists()
    assert (directory / "shared.txt").exists()
    assert _record(directory)["commands"] == {"cmd": ["new.txt"], "other": ["shared.txt"]}


def test_stale_files_stay_until_every_new_file_is_written(tmp_path):
    before = OutputDir(tmp_path, "cmd")
    before.write_text("old.txt", "old\n")
    before.finish()
    again = OutputDir(tmp_path, "cmd").claim(["new.txt", "second.txt"])
    again.write_text("new.txt", "new\n")

    def disk_full(path):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError):
        again.write("second.txt", disk_full)
    assert (tmp_path / "old.txt").read_text() == "old\n"  # the run did not finish
    assert "old.txt" in _record(tmp_path)["commands"]["cmd"]  # a later run still removes it
