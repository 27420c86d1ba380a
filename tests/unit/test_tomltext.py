"""Scenario files are read with bounded resources: regular files only, at most 1 MiB, nested at
most MAX_DEPTH deep; anything else is one ScenarioError, found before it can block or eat
memory."""

import os
import signal
from pathlib import Path

import pytest

import telepass
from telepass.config.tomltext import MAX_DEPTH, MAX_FILE_BYTES, parse, read_file


@pytest.fixture
def deadline():
    """Fail instead of hanging: a FIFO that blocks would stop the suite."""
    def expired(*_):
        raise TimeoutError("blocked reading a scenario")
    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path, deadline):
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    with pytest.raises(telepass.ScenarioError, match="cannot read: a FIFO, not a scenario file"):
        telepass.config.loading.load_scenario(fifo)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero here")
def test_an_endless_device_is_refused_unread(deadline):
    with pytest.raises(telepass.ScenarioError,
                       match="/dev/zero: cannot read: a character device, not a scenario file"):
        telepass.config.loading.load_scenario("/dev/zero")


def test_a_directory_is_refused(tmp_path):
    with pytest.raises(telepass.ScenarioError, match="cannot read: a directory"):
        read_file(tmp_path, str(tmp_path))


def test_the_size_limit_is_1_mib(tmp_path):
    path = tmp_path / "big.toml"
    path.write_bytes(b"#" * (MAX_FILE_BYTES - 1) + b"\n")  # a comment line of exactly 1 MiB
    assert len(read_file(path, "big.toml")) == MAX_FILE_BYTES == 2**20
    path.write_bytes(b"#" * MAX_FILE_BYTES + b"\n")
    with pytest.raises(telepass.ScenarioError) as err:
        read_file(path, "big.toml")
    assert str(err.value) == ("big.toml: cannot read: 1048577 bytes is over the 1 MiB limit of "
                              "a scenario file")


def test_not_utf8_is_refused_with_where(tmp_path):
    path = tmp_path / "x.toml"
    path.write_bytes(b"name = 1\n\xff")
    with pytest.raises(telepass.ScenarioError, match=r"not UTF-8 text \(invalid start byte at "
                                                     r"byte 9\)"):
        read_file(path, "x.toml")


def _arrays(n: int) -> str:
    return "a = " + "[" * n + "1" + "]" * n


def _tables(n: int) -> str:
    return ".".join(f"t{i}" for i in range(n + 1)) + " = 1"  # the last part is the value's key


def test_the_depth_limit_counts_tables_and_arrays():
    assert parse(_arrays(MAX_DEPTH), "f") and parse(_tables(MAX_DEPTH), "f")
    for text in (_arrays(MAX_DEPTH + 1), _tables(MAX_DEPTH + 1)):
        with pytest.raises(telepass.ScenarioError,
                           match=f"f: nested more than {MAX_DEPTH} tables or arrays deep"):
            parse(text, "f")


def test_nesting_too_deep_for_the_parser_is_the_same_error():
    with pytest.raises(telepass.ScenarioError, match="f: nested more than"):
        parse("a = " + "[" * 100_000 + "]" * 100_000, "f")
    with pytest.raises(telepass.ScenarioError, match="f: nested more than"):
        parse("a = " + "{b = " * 50_000 + "1" + "}" * 50_000, "f")


def test_an_override_value_is_held_to_the_same_depth():
    with pytest.raises(telepass.ScenarioError,
                       match="--set: controller.kp: nested more than"):
        telepass.config.loading.load_scenario("paper", ["controller.kp=" + "[" * 5000 + "]" * 5000])


def test_a_long_value_is_cut_in_the_message():
    with pytest.raises(telepass.ScenarioError) as err:
        telepass.config.loading.load_scenario("paper", {"controller.kp": "x" * 10**6})
    assert len(str(err.value)) < 200
    assert "(1000002 characters)" in str(err.value)
