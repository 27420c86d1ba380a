"""A sweep's directory: its manifest, one file per finished chunk, written atomically.

`DIR/sweep.json` says what the sweep is; `DIR/chunks/NNNNNN.npz` holds a finished chunk. A
chunk file appears only complete (written to a temporary name, then renamed), so after any
interruption the chunks on disk are exactly the finished ones, and the same command resumes
with the rest. A directory that holds another sweep, or files of the same names that telepass
did not write (`telepass.outputs`), is refused: nothing there is overwritten. Which sweep it is
goes by IDENTITY; the provenance fields of the manifest (the command, the overrides given) are
rewritten by each run, so a resume with other `--workers` is the same sweep.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from telepass.errors import ScenarioError
from telepass.jsontext import finite, to_json
from telepass.outputs import OutputDir, write_atomically

MANIFEST = "sweep.json"
CHUNKS = "chunks"
FORMAT = "telepass-sweep/1"
IDENTITY = ("format", "scenario", "grid", "tdpc", "keep_timeseries")  # what makes the sweep


class SweepStore:
    """Finished chunks of one sweep in `output_dir`, checked against its manifest."""

    def __init__(self, output_dir: OutputDir, manifest: dict[str, Any], outputs: list[str]):
        self.directory = output_dir.path
        self.manifest = {"format": FORMAT, **manifest}
        self.output_dir = output_dir
        self.outputs = outputs

    def open(self) -> None:
        """Create the directory or check that it holds this very sweep (ScenarioError if not)."""
        d = self.directory
        self.output_dir.claim([MANIFEST, CHUNKS, *self.outputs])
        path = d / MANIFEST
        if path.exists():
            try:
                found = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                found = None
            if not isinstance(found, dict) or found.get("format") != FORMAT:
                raise ScenarioError("--out", None, f"{path} is not a telepass sweep manifest; "
                                    "choose another --out")
            if _canonical(found) != _canonical(self.manifest):
                raise ScenarioError("--out", None, f"{d} holds a different sweep (scenario, "
                                    "grid or presets differ); choose another --out to keep it")
        self.output_dir.write_text(MANIFEST, to_json(self.manifest))
        self.output_dir.remember(CHUNKS)
        (d / CHUNKS).mkdir(exist_ok=True)
        for stale in (d / CHUNKS).glob(".*.tmp.npz"):  # ours, from a killed write
            stale.unlink(missing_ok=True)

    def _chunk_path(self, index: int) -> Path:
        return self.directory / CHUNKS / f"{index:06d}.npz"

    def load(self, index: int, n_rows: int, n_cols: int) -> dict[str, np.ndarray] | None:
        """A finished chunk, or None when it is missing or not what this sweep expects."""
        path = self._chunk_path(index)
        if not path.exists():
            return None
        try:
            with np.load(path) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError, EOFError):
            return None
        values = arrays.get("values")
        if values is None or values.shape != (n_rows, n_cols):
            return None
        return arrays

    def save(self, index: int, arrays: dict[str, np.ndarray]) -> None:
        write_atomically(self._chunk_path(index), lambda p: _savez(p, arrays))


def _savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with path.open("wb") as fh:
        np.savez(fh, **arrays)


def _canonical(manifest: dict[str, Any]) -> str:
    return json.dumps(finite({key: manifest.get(key) for key in IDENTITY}), sort_keys=True)
