"""Output directories: telepass overwrites only what it wrote there itself, never half a file,
and a rerun leaves no stale outputs of its previous run behind.

Each directory telepass writes to holds a record, `.telepass-outputs.json`, of the names each
command wrote there: `{"format": "telepass-outputs/2", "commands": {"run": [...], ...}}`. Before
a command writes anything, `claim` checks every name it is about to write: a file (or folder)
of that name that is in no command's record belongs to someone else, and the command stops
with a ScenarioError before touching anything. Every file is written under a temporary name and
renamed when complete, so a failed write (full disk, read-only directory) raises OSError and
leaves the old file, or none, never a partial one. After its last write, `finish` removes what
the same command wrote there before and did not write this time (see `finish`); what other
commands wrote is kept. A name belongs to the command that wrote it last.

A record of the previous release (a plain JSON list of names) is read as names telepass wrote
but no command owns (`unattributed`): they may be overwritten, are never removed, and go to the
command that writes them next.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from telepass.errors import ScenarioError
from telepass.jsontext import to_json

RECORD = ".telepass-outputs.json"
FORMAT = "telepass-outputs/2"
UNATTRIBUTED = "unattributed"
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


def _names(value: object) -> set[str]:
    return {v for v in value if isinstance(v, str)} if isinstance(value, list) else set()


def _plain(name: str) -> bool:
    """A file name in the directory itself: no path separator, not `.`/`..`, not the record."""
    return bool(name) and "/" not in name and "\\" not in name and name not in (
        ".", "..", RECORD)


class OutputDir:
    """A directory the command `command` writes named outputs into, guarded by its record."""

    def __init__(self, directory: str | Path, command: str, source: str = "--out"):
        self.path = Path(directory)
        self.command = command
        self.source = source
        self.written: set[str] = set()

    def _record(self) -> dict[str, set[str]]:
        """Names by command ("unattributed": from a previous release's plain list)."""
        try:
            data = json.loads((self.path / RECORD).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}
        if isinstance(data, list):
            return {UNATTRIBUTED: _names(data)}
        if not (isinstance(data, dict) and data.get("format") == FORMAT):
            return {}
        commands = data.get("commands")
        record = {cmd: _names(names) for cmd, names in commands.items()} if isinstance(
            commands, dict) else {}
        record[UNATTRIBUTED] = _names(data.get(UNATTRIBUTED))
        return record

    def _save(self, record: dict[str, set[str]]) -> None:
        commands = {cmd: sorted(names) for cmd, names in sorted(record.items())
                    if names and cmd != UNATTRIBUTED}
        data: dict[str, object] = {"format": FORMAT, "commands": commands}
        if record.get(UNATTRIBUTED):
            data[UNATTRIBUTED] = sorted(record[UNATTRIBUTED])
        self.path.mkdir(parents=True, exist_ok=True)
        text = to_json(data)
        write_atomically(self.path / RECORD, lambda p: p.write_text(text, encoding="utf-8"))

    def claim(self, names: Iterable[str]) -> OutputDir:
        """Refuse if one of `names` exists there and telepass did not write it.

        Call it before the work, so a refusal costs nothing and changes nothing; the
        directory itself is made by the first write.
        """
        if self.path.exists() and not self.path.is_dir():
            raise ScenarioError(self.source, None, f"{self.path} is not a directory")
        ours = set().union(*self._record().values())
        for name in names:
            if name not in ours and (self.path / name).exists():
                raise ScenarioError(self.source, None, f"{self.path / name} exists and was not "
                                    "written by telepass; choose another --out or remove it")
        return self

    def remember(self, *names: str) -> None:
        """Record `names` as this command's (for folders telepass creates itself)."""
        self.written.update(names)
        record = self._record()
        mine = record.setdefault(self.command, set())
        moved = False
        for name in names:
            for owner, owned in record.items():
                if owner != self.command and name in owned:
                    owned.discard(name)
                    moved = True
        if set(names) <= mine and not moved:
            return
        mine.update(names)
        self._save(record)

    def write(self, name: str, write: Callable[[Path], object]) -> Path:
        """Write one output atomically (`write(tmp_path)`) and record it."""
        self.remember(name)
        path = self.path / name
        write_atomically(path, write)
        return path

    def write_text(self, name: str, text: str) -> Path:
        return self.write(name, lambda p: p.write_text(text, encoding="utf-8"))

    def finish(self) -> list[str]:
        """After the command's last write: remove its stale outputs; returns their names.

        Stale: recorded for this command and not written (or remembered) by it this time. Only
        a regular file is removed, whose name is a plain file name that no other command's
        record holds, and never a symlink or a folder; the rest is just dropped from the record.
        """
        record = self._record()
        others = set().union(*(names for cmd, names in record.items() if cmd != self.command))
        removed = []
        for name in sorted(record.get(self.command, set()) - self.written):
            path = self.path / name
            if _plain(name) and name not in others and not path.is_symlink() and path.is_file():
                path.unlink()
                removed.append(name)
        record[self.command] = set(self.written)
        self._save(record)
        return removed
