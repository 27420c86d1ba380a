"""Default output directories: a scenario's `name` made a safe directory name, never a path.

`telepass run`, `sweep` and `complementarity` write, without `--out`, into
`telepass-out/<slug>`, `telepass-out/sweep-<slug>` and `telepass-out/complementarity-<slug>`.
The slug keeps letters, digits, `-`, `_`, `.` and `+`; every run of other characters (a path
separator, a space, a control character) and of two or more dots becomes one `-`; leading
dots and dashes go, so neither `..` nor a hidden name is left; a name that leaves nothing is
`scenario`; a slug longer than 80 characters is cut and ends with 8 hex digits of the name's
SHA-256, so that long names stay apart. The schema (`telepass.config.schema`) refuses control
characters (NUL, newlines) in a name.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

ROOT = Path("telepass-out")
MAX_SLUG = 80
_UNSAFE = re.compile(r"(?:[^\w.+-]|\.{2,})+")  # \w: Unicode letters and digits, and "_"


def slug(name: str) -> str:
    """`name` as one safe file name: no separator, no `..`, not hidden, not empty."""
    text = _UNSAFE.sub("-", name).lstrip(".-")
    text = text or "scenario"
    if len(text) > MAX_SLUG:
        digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:8]
        text = f"{text[:MAX_SLUG - 9].rstrip('.-')}-{digest}"
    return text


def default_out(name: str, prefix: str = "") -> Path:
    """`telepass-out/<prefix><slug of name>`, the default `--out` of a command."""
    return ROOT / f"{prefix}{slug(name)}"
