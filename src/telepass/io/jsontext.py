"""The one JSON writer of every telepass output: strict JSON, never NaN or Infinity.

A metric can overflow (a run that diverges) and Python's json module would then write `NaN` or
`Infinity`, which is not JSON and which strict readers reject. `to_json` first turns every
non-finite float into null (and numpy scalars and arrays into plain values), then serialises
with `allow_nan=False`, so a value that slipped past the conversion fails loudly here instead of
writing a file nobody can read.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def finite(value: Any) -> Any:
    """`value` with non-finite floats as None, tuples and arrays as lists, numpy scalars plain."""
    if isinstance(value, dict):
        return {key: finite(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [finite(item) for item in value]
    if isinstance(value, np.ndarray):
        return finite(value.tolist())
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        number = float(value)
        return number if math.isfinite(number) else None
    return value


def to_json(value: Any, *, compact: bool = False) -> str:
    """Strict JSON text of `value`: indented, ending in a newline (one line if `compact`)."""
    if compact:
        return json.dumps(finite(value), allow_nan=False, separators=(",", ":"))
    return json.dumps(finite(value), allow_nan=False, indent=2) + "\n"
