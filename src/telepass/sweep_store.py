"""A sweep's directory: its manifest, one file per finished chunk, written atomically.

`DIR/sweep.json` says what the sweep is; `DIR/chunks/NNNNNN.npz` holds a finished chunk. A
chunk file appears only complete (written to a temporary name, then renamed), so after any
interruption the chunks on disk are exactly the finished ones, and the same command resumes
with the rest. A directory that holds another sweep, or files of the same names that telepass
did not write, is refused: nothing there is overwritten.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from telepass.errors import ScenarioError

MANIFEST = "sweep.json"
CHUNKS = "chunks"
FORMAT = "telepass-sweep/1"
_UMASK = os.umask(0)
os.umask(_UMASK)


def write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """Call `write(tmp)` on a temporary file next to `path`, then rename it to `path`.

    A failed write (full disk, read-only directory) raises OSError and leaves no partial file.
    """
    # The real suffix last, so writers that go by it (matplotlib) see the right format.
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}",
                                    dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # as a plain open() would have made it
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def refuse_foreign(directory: Path, names: list[str], marker: str, source: str) -> None:
    """Refuse `directory` when one of `names` is there but `marker` (our manifest) is not."""
    if (directory / marker).exists():
        return
    for name in names:
        if (directory / name).exists():
            raise ScenarioError(source, None, f"{directory / name} exists and was not written "
                                "by telepass for this job; choose another --out")


class SweepStore:
    """Finished chunks of one sweep in `directory`, checked against its manifest."""

    def __init__(self, directory: Path, manifest: dict[str, Any], outputs: list[str]):
        self.directory = Path(directory)
        self.manifest = {"format": FORMAT, **manifest}
        self.outputs = outputs

    def open(self) -> None:
        """Create the directory or check that it holds this very sweep (ScenarioError if not)."""
        d = self.directory
        if d.exists() and not d.is_dir():
            raise ScenarioError("--out", None, f"{d} is not a directory")
        d.mkdir(parents=True, exist_ok=True)
        path = d / MANIFEST
        refuse_foreign(d, [*self.outputs, CHUNKS], MANIFEST, "--out")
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
        else:
            text = json.dumps(self.manifest, indent=1) + "\n"
            write_atomically(path, lambda p: p.write_text(text, encoding="utf-8"))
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
    return json.dumps(manifest, sort_keys=True)
