"""Output directories: telepass overwrites only what it wrote there itself, never half a file.

Each directory telepass writes to holds a record, `.telepass-outputs.json`, of the names it
wrote. Before a command writes anything, `claim` checks every name it is about to write: a
file (or folder) of that name that is not in the record belongs to someone else, and the
command stops with a ScenarioError before touching anything. Every file is written under a
temporary name and renamed when complete, so a failed write (full disk, read-only directory)
raises OSError and leaves the old file, or none, never a partial one.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from telepass.errors import ScenarioError

RECORD = ".telepass-outputs.json"
_UMASK = os.umask(0)
os.umask(_UMASK)


def write_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """Call `write(tmp)` on a temporary file next to `path`, then rename it to `path`."""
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


class OutputDir:
    """A directory telepass writes named outputs into, guarded by its record."""

    def __init__(self, directory: str | Path, source: str = "--out"):
        self.path = Path(directory)
        self.source = source

    def _record(self) -> set[str]:
        try:
            names = json.loads((self.path / RECORD).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return set()
        return set(names) if isinstance(names, list) else set()

    def claim(self, names: Iterable[str]) -> OutputDir:
        """Refuse if one of `names` exists there and telepass did not write it.

        Call it before the work, so a refusal costs nothing and changes nothing; the
        directory itself is made by the first write.
        """
        if self.path.exists() and not self.path.is_dir():
            raise ScenarioError(self.source, None, f"{self.path} is not a directory")
        ours = self._record()
        for name in names:
            if name not in ours and (self.path / name).exists():
                raise ScenarioError(self.source, None, f"{self.path / name} exists and was not "
                                    "written by telepass; choose another --out or remove it")
        return self

    def remember(self, *names: str) -> None:
        """Add `names` to the record (for folders telepass creates itself)."""
        ours = self._record()
        if set(names) <= ours:
            return
        self.path.mkdir(parents=True, exist_ok=True)
        text = json.dumps(sorted(ours | set(names)), indent=1) + "\n"
        write_atomically(self.path / RECORD, lambda p: p.write_text(text, encoding="utf-8"))

    def write(self, name: str, write: Callable[[Path], object]) -> Path:
        """Write one output atomically (`write(tmp_path)`) and record it."""
        self.remember(name)
        path = self.path / name
        write_atomically(path, write)
        return path

    def write_text(self, name: str, text: str) -> Path:
        return self.write(name, lambda p: p.write_text(text, encoding="utf-8"))
