"""The CSV time series is written a block of rows at a time (bounded memory), and is the same
text whichever the block size."""

import csv

import telepass
from telepass.sim import result as result_module


def test_blocks_of_rows_write_the_same_csv(tmp_path, monkeypatch):
    run = telepass.simulate(telepass.load_scenario("paper", {"duration": 9.0}), "extended")
    whole = run.to_csv(tmp_path / "whole.csv").read_bytes()
    monkeypatch.setattr(result_module, "CSV_BLOCK", 1000)  # 9001 rows: 10 blocks, the last short
    assert run.to_csv(tmp_path / "blocks.csv").read_bytes() == whole
    with (tmp_path / "blocks.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == 1 + 9001
    assert float(rows[-1][0]) == 9.0 and float(rows[-1][2]) == run.q_s[-1]
