"""TOML read with bounded resources: regular files only, of limited size and nesting.

A scenario file is a few kilobytes of tables one or two deep. Whatever else is named as one
is refused, with one ScenarioError, before it can block or eat memory: a FIFO (it would wait
for a writer), a device such as /dev/zero (endless), a directory, a file over
`MAX_FILE_BYTES`, and a document or value nested more than `MAX_DEPTH` tables/arrays deep.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from telepass.errors import ScenarioError

MAX_FILE_BYTES = 2**20  # 1 MiB; the paper scenario is 1.5 kB
MAX_DEPTH = 8  # the paper's deepest value, environment.segments.1.stiffness, is 3 deep
_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR,
          "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def read_file(path: Path, source: str) -> str:
    """The UTF-8 text of a regular file of at most MAX_FILE_BYTES."""
    try:
        _check_regular(os.stat(path), source)  # before opening: a FIFO's open() would block
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            _check_regular(os.fstat(fh.fileno()), source)  # the file opened, not a swapped one
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(source, None, f"cannot read: {exc.strerror or exc}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError(source, None, _too_large())
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, None, f"cannot read: not UTF-8 text ({exc.reason} at byte "
                            f"{exc.start})") from None


def _check_regular(info: os.stat_result, source: str) -> None:
    if not stat.S_ISREG(info.st_mode):
        kind = next((name for test, name in _KINDS if test(info.st_mode)), "not a regular file")
        raise ScenarioError(source, None, f"cannot read: {kind}, not a scenario file")
    if info.st_size > MAX_FILE_BYTES:
        raise ScenarioError(source, None, _too_large(info.st_size))


def _too_large(size: int | None = None) -> str:
    what = f"{size} bytes" if size is not None else "it"
    return f"cannot read: {what} is over the {MAX_FILE_BYTES // 2**20} MiB limit of a scenario file"


def parse(text: str, source: str) -> dict[str, Any]:
    """A TOML document, refused when malformed or nested more than MAX_DEPTH deep."""
    try:
        return loads(text, source, None)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, None, f"malformed TOML: {exc}") from None


def loads(text: str, source: str, key: str | None) -> dict[str, Any]:
    """`tomllib.loads`, refused (naming `source` and `key`) when nested too deep."""
    try:
        data = tomllib.loads(text)
    except RecursionError:  # arrays or inline tables nested thousands deep
        raise ScenarioError(source, key, _too_deep()) from None
    check_depth(data, source, key)
    return data


def check_depth(value: Any, source: str, key: str | None) -> None:
    """Refuse tables/arrays nested more than MAX_DEPTH deep (the document itself is 0)."""
    stack = [(value, 0)]
    while stack:  # no recursion: the depth is what is being checked
        node, depth = stack.pop()
        children = node.values() if isinstance(node, dict) else node if isinstance(
            node, list) else ()
        for child in children:
            if isinstance(child, dict | list):
                if depth + 1 > MAX_DEPTH:
                    raise ScenarioError(source, key, _too_deep())
                stack.append((child, depth + 1))


def _too_deep() -> str:
    return f"nested more than {MAX_DEPTH} tables or arrays deep"
