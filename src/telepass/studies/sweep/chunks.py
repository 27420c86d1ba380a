"""One finished chunk of a sweep on disk, `chunks/NNNNNN.npz`, tied to its sweep and checked.

A chunk file is a NumPy `.npz` (an uncompressed zip of `.npy` arrays, no pickles) holding

| array | dtype, shape | value |
|---|---|---|
| `format` | str, () | `"telepass-chunk/1"` |
| `fingerprint` | str, () | the sweep's fingerprint (`sweep.json`'s `fingerprint`) |
| `index` | `<i8`, () | the chunk's number, NNNNNN of its file name |
| `points` | `<i8`, (n,) | the flat indices of its points, consecutive, in C order of the grid |
| `values` | `<f8`, (n, columns) | the metrics, one row per point, columns as in `sweep.csv` |
| `series` | `<f8`, (n, signals, samples) | with `--keep-timeseries` only: the time series |
| `checksum` | str, () | `"sha256:"` + SHA-256, see below |

The checksum is the SHA-256 of the fingerprint's UTF-8 bytes followed by the raw bytes (C
order, little-endian) of `index`, `points`, `values` and, if there, `series`.

`load` returns a chunk only when every one of these is what this sweep expects there; anything
else (another sweep's chunk, another index's, an edited, truncated or foreign file, an integer,
boolean or verdict column that is not a whole number in range, a time series with NaN in a run
that did not diverge) is None: the chunk is run again. It never raises for a bad file; only a
symlink or a non-file where a chunk goes is refused (ScenarioError).
"""

from __future__ import annotations

import hashlib
import os
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from telepass.errors import ScenarioError
from telepass.io.record import shown

FORMAT = "telepass-chunk/1"
HEADER_SLACK = 4096  # bytes a member may have beyond its data (the .npy header)


@dataclass(frozen=True)
class Expected:
    """What the chunk `index` of one sweep must hold."""

    fingerprint: str
    index: int
    start: int  # flat index of its first point
    count: int
    kinds: tuple[type, ...]  # of the metric columns: bool, int, str (a verdict index), float
    n_verdicts: int
    diverged: int  # the column of `diverged`
    series: tuple[int, int] | None  # (signals, samples) when time series are kept

    def shapes(self) -> dict[str, tuple[int, ...]]:
        shapes = {"format": (), "fingerprint": (), "index": (), "points": (self.count,),
                  "values": (self.count, len(self.kinds)), "checksum": ()}
        if self.series is not None:
            shapes["series"] = (self.count, *self.series)
        return shapes


def checksum(fingerprint: str, index: np.ndarray, points: np.ndarray, values: np.ndarray,
             series: np.ndarray | None) -> str:
    digest = hashlib.sha256(fingerprint.encode("utf-8"))
    for array in (index, points, values, series):
        if array is not None:
            digest.update(np.ascontiguousarray(array).data)
    return "sha256:" + digest.hexdigest()


def save(path: Path, expected: Expected, values: np.ndarray, series: np.ndarray | None) -> None:
    """Write the chunk file to `path` (a temporary name; the caller renames it)."""
    arrays = {"format": np.array(FORMAT), "fingerprint": np.array(expected.fingerprint),
              "index": np.array(expected.index, dtype="<i8"),
              "points": np.arange(expected.start, expected.start + expected.count, dtype="<i8"),
              "values": np.ascontiguousarray(values, dtype="<f8")}
    if series is not None:
        arrays["series"] = np.ascontiguousarray(series, dtype="<f8")
    arrays["checksum"] = np.array(checksum(expected.fingerprint, arrays["index"],
                                           arrays["points"], arrays["values"],
                                           arrays.get("series")))
    with path.open("wb") as fh:
        np.savez(fh, **arrays)


def load(path: Path, expected: Expected, source: str = "--out") -> dict[str, np.ndarray] | None:
    """The chunk's `values` (and `series`) when the file is this very chunk, else None."""
    try:
        info = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    if not stat.S_ISREG(info.st_mode):
        kind = "a symbolic link" if stat.S_ISLNK(info.st_mode) else "not a regular file"
        raise ScenarioError(source, None, f"{shown(path)} is {kind} where telepass keeps a "
                            "finished chunk; remove it")
    shapes = expected.shapes()
    sizes = {name: 8 * int(np.prod(shape)) + HEADER_SLACK for name, shape in shapes.items()}
    if info.st_size > sum(sizes.values()) + 1024 * len(sizes):
        return None
    try:
        arrays = _read(path, sizes)
    except Exception:  # noqa: BLE001 - whatever is wrong with the file, the chunk is rerun
        return None
    if arrays is None or not _matches(arrays, expected, shapes):
        return None
    return {name: arrays[name] for name in ("values", "series") if name in arrays}


def _read(path: Path, sizes: dict[str, int]) -> dict[str, np.ndarray] | None:
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
    with os.fdopen(fd, "rb") as fh, zipfile.ZipFile(fh) as zf:
        members = {info.filename: info for info in zf.infolist()}
        if set(members) != {f"{name}.npy" for name in sizes}:
            return None
        if any(members[f"{name}.npy"].file_size > size for name, size in sizes.items()):
            return None
        arrays = {}
        for name in sizes:
            with zf.open(members[f"{name}.npy"]) as member:
                arrays[name] = np.lib.format.read_array(member, allow_pickle=False)
        return arrays


def _matches(arrays: dict[str, np.ndarray], expected: Expected,
             shapes: dict[str, tuple[int, ...]]) -> bool:
    for name, shape in shapes.items():
        array = arrays[name]
        kind = "U" if name in ("format", "fingerprint", "checksum") else None
        dtype_ok = array.dtype.kind == "U" if kind else array.dtype == np.dtype(
            "<i8" if name in ("index", "points") else "<f8")
        if array.shape != shape or not dtype_ok:
            return False
    if (str(arrays["format"]) != FORMAT or str(arrays["fingerprint"]) != expected.fingerprint
            or int(arrays["index"]) != expected.index):
        return False
    points = np.arange(expected.start, expected.start + expected.count)
    if not np.array_equal(arrays["points"], points):
        return False
    series = arrays.get("series")
    if str(arrays["checksum"]) != checksum(expected.fingerprint, arrays["index"],
                                           arrays["points"], arrays["values"], series):
        return False
    return _plausible(arrays["values"], series, expected)


def _plausible(values: np.ndarray, series: np.ndarray | None, expected: Expected) -> bool:
    """Columns that are never null hold whole numbers in range; a time series has NaN (no
    data) only in a run that diverged."""
    for j, kind in enumerate(expected.kinds):
        if kind is float:
            continue
        column = values[:, j]
        upper = 1 if kind is bool else (expected.n_verdicts - 1 if kind is str else np.inf)
        if not (np.all(np.isfinite(column)) and np.all(column == np.round(column))
                and np.all(column >= 0) and np.all(column <= upper)):
            return False
    if series is not None:
        for row in np.flatnonzero(values[:, expected.diverged] == 0):  # no copy of the series
            if np.isnan(series[row]).any():
                return False
    return True
