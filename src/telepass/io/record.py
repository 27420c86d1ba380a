"""The output record `.telepass-outputs.json`: read strictly, written in one canonical form.

    {"format": "telepass-outputs/2",
     "commands": {"run": ["figure-none.png", "metrics.json", ...], "design": [...]},
     "unattributed": [...]}            # optional: names of a previous release's record

A name belongs to the command that wrote it last. A record of telepass 0.1.0 before this
format, a plain JSON list of names, is read as `unattributed`. Anything else under that name
(not JSON, another format, a name that is not a plain file name) is not a telepass record:
`read_record` refuses it, so it is never overwritten and none of its names is followed.
"""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

from telepass.errors import ScenarioError
from telepass.io.jsontext import to_json

RECORD = ".telepass-outputs.json"
FORMAT = "telepass-outputs/2"
UNATTRIBUTED = "unattributed"
MAX_BYTES = 64 * 2**20
RESERVED = (RECORD, ".telepass-outputs.lock")

Record = dict[str, set[str]]  # names by command (UNATTRIBUTED: from the plain-list record)


def shown(path: Path | str) -> str:
    """A path for a one-line message (its repr when it holds a newline or the like)."""
    text = str(path)
    return text if text.isprintable() else repr(text)


def plain(name: object) -> bool:
    """A file name in the directory itself: a non-empty printable string without a path
    separator or NUL, not `.` or `..`, at most 255 bytes, not the record or the lock."""
    return (isinstance(name, str) and bool(name) and name.isprintable() and "/" not in name
            and "\\" not in name and name not in (".", "..", *RESERVED)
            and len(name.encode("utf-8", "surrogatepass")) <= 255)


def read_regular(path: Path, source: str, limit: int = MAX_BYTES) -> bytes:
    """The bytes of the regular file `path`, never through a symlink, never from a FIFO or a
    device; FileNotFoundError when there is none; ScenarioError for anything else there."""
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0) | getattr(
        os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except (FileNotFoundError, NotADirectoryError):
        raise
    except OSError as exc:
        problem = ("is a symbolic link; telepass never follows one, remove it"
                   if exc.errno == errno.ELOOP else f"cannot be read ({exc.strerror})")
        raise ScenarioError(source, None, f"{shown(path)} {problem}") from None
    with os.fdopen(fd, "rb") as fh:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioError(source, None, f"{shown(path)} is not a regular file")
        if info.st_size > limit:
            raise ScenarioError(source, None, f"{shown(path)} is larger than {limit} bytes")
        return fh.read(info.st_size + 1)  # not read(limit): that would allocate the limit


def read_record(directory: Path, source: str = "--out") -> Record:
    """The record of `directory` ({} when there is none); ScenarioError when the file of that
    name is not a telepass record or names something that is not a plain file name."""
    path = directory / RECORD
    try:
        text = read_regular(path, source)
    except (FileNotFoundError, NotADirectoryError):
        return {}

    def refuse(why: str) -> ScenarioError:
        return ScenarioError(source, None, f"{shown(path)} is not a telepass output record "
                             f"({why}); choose another --out or remove it")

    try:
        data = json.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        raise refuse("not JSON") from None
    if isinstance(data, list):
        return {UNATTRIBUTED: _names(data, refuse)}
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise refuse(f"its format is not {FORMAT}")
    commands = data.get("commands")
    if not isinstance(commands, dict):
        raise refuse("no commands")
    if UNATTRIBUTED in commands:
        raise refuse(f"a command named {UNATTRIBUTED}")
    record = {command: _names(names, refuse) for command, names in commands.items()}
    record[UNATTRIBUTED] = _names(data.get(UNATTRIBUTED, []), refuse)
    return record


def _names(value: object, refuse) -> set[str]:
    if not isinstance(value, list):
        raise refuse("a list of names is not a JSON list")
    for name in value:
        if not plain(name):
            raise refuse(f"{name!r} is not a plain file name")
    return set(value)


def record_text(record: Record) -> str:
    """The canonical JSON text of `record` (names sorted, empty commands left out)."""
    commands = {cmd: sorted(names) for cmd, names in sorted(record.items())
                if names and cmd != UNATTRIBUTED}
    data: dict[str, object] = {"format": FORMAT, "commands": commands}
    if record.get(UNATTRIBUTED):
        data[UNATTRIBUTED] = sorted(record[UNATTRIBUTED])
    return to_json(data)
