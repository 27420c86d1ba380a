"""The flat forms of the records that cross into compiled code, derived from their fields.

A record is a NamedTuple whose annotations give each field's kind: `float`, `int`, `bool`,
`Vec[n]` (a tuple of n floats) or `np.ndarray` (a float array, kept beside the row). Its row
is its other fields in order as float64: booleans as 1.0 / 0.0, a `Vec`'s n floats in place.
Every packing and unpacking of a record is made here from that field list, so a new field is
one edit to the record:

- `to_row(record)`, `from_row(cls, row, *arrays)`: in Python;
- `reader(cls)`: compiled `read(row, *arrays)` -> record (arrays in field order);
- `batch_reader(cls)`: compiled `read(rows, arrays, lengths, i)`: record i of a `stack`;
- `writer(cls)`: compiled `write(row, record)`, the row in place (no arrays);
- `columns(cls or names)`: each field's first column, by name (constants in compiled code);
- `replacer(cls, names)`: compiled `replace(record, *values)`: `record` with fields `names`
  set to `values` (numba has no `_replace`);
- `maker(cls)`: compiled `make(*fields without a default)` -> record, the defaults filled in
  (numba itself does not fill a NamedTuple's defaults: its record would lack those fields).

The compiled ones are generated once at import (`exec` of the same straight-line code one
would write by hand, so their callers compile to the same machine code). Having no file, they
are not cached themselves: they are inlined into, or linked with, their cached callers.
"""

from __future__ import annotations

import functools
import math
import typing
from collections import namedtuple
from typing import Annotated, NamedTuple

import numpy as np
from numba import njit

from telepass.sim.jit import JIT

KINDS = ("float", "int", "bool", "vec", "array")


class Vec:
    """Annotation of a field that is a tuple of n floats: `gains: Vec[6]`."""

    def __init__(self, n: int):
        self.n = n

    def __class_getitem__(cls, n: int):
        return Annotated[tuple, cls(n)]


class Field(NamedTuple):
    name: str
    kind: str  # one of KINDS
    column: int  # first column in the row (-1: an array, not in the row)
    width: int  # columns in the row (an array: 0)


@functools.cache
def fields(cls: type) -> tuple[Field, ...]:
    """The layout of record `cls`, from its annotations; refuses a field of another kind."""
    hints = typing.get_type_hints(cls, include_extras=True)
    out, column = [], 0
    for name in cls._fields:
        hint = hints[name]
        vec = [m for m in getattr(hint, "__metadata__", ()) if isinstance(m, Vec)]
        if vec:
            kind, width = "vec", vec[0].n
            default = cls._field_defaults.get(name)
            if default is not None and len(default) != width:
                raise TypeError(f"{cls.__name__}.{name}: default of {len(default)} floats, "
                                f"annotated Vec[{width}]")
        elif hint in (float, int, bool):
            kind, width = hint.__name__, 1
        elif hint is np.ndarray:
            kind, width = "array", 0
        else:
            raise TypeError(f"{cls.__name__}.{name}: a record field is float, int, bool, "
                            f"Vec[n] or np.ndarray, not {hint!r}")
        out.append(Field(name, kind, column if width else -1, width))
        column += width
    return tuple(out)


def width(cls: type) -> int:
    """Columns of the row of record `cls`."""
    return sum(f.width for f in fields(cls))


def arrays(cls: type) -> tuple[str, ...]:
    """The names of the array fields of `cls`, in order."""
    return tuple(f.name for f in fields(cls) if f.kind == "array")


def to_row(record) -> np.ndarray:
    """`record`'s row (float64; its arrays are not in it)."""
    values: list[float] = []
    for f, value in zip(fields(type(record)), record, strict=True):
        if f.kind == "vec":
            if len(value) != f.width:
                raise ValueError(f"{type(record).__name__}.{f.name}: {len(value)} values, "
                                 f"not {f.width}")
            values.extend(float(v) for v in value)
        elif f.kind != "array":
            values.append(float(value))
    return np.array(values, dtype=np.float64)


def from_row(cls: type, row, *array_values):
    """The inverse of `to_row`, in Python; `array_values`: the array fields, in order."""
    given = iter(array_values)
    values: list = []
    for f in fields(cls):
        c = f.column
        if f.kind == "array":
            values.append(next(given))
        elif f.kind == "vec":
            values.append(tuple(float(v) for v in row[c:c + f.width]))
        elif f.kind == "bool":
            values.append(bool(row[c] != 0.0))
        else:
            values.append(int(row[c]) if f.kind == "int" else float(row[c]))
    return cls(*values)


def stack(records: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows (R, width), arrays (R, array fields, longest) padded with 0, their lengths (R,
    array fields)) of records of one class: the batch form `batch_reader` reads."""
    cls = type(records[0])
    names = arrays(cls)
    values = [[np.asarray(getattr(r, n), dtype=np.float64) for n in names] for r in records]
    lengths = np.array([[len(a) for a in v] for v in values], dtype=np.int64)
    lengths = lengths.reshape(len(records), len(names))
    out = np.zeros((len(records), len(names), int(lengths.max(initial=0))))
    for i, v in enumerate(values):
        for j, a in enumerate(v):
            out[i, j, :len(a)] = a
    rows = np.array([to_row(r) for r in records]).reshape(len(records), width(cls))
    return rows, out, lengths


def _value(f: Field, at: str) -> str:
    """The source of field `f` read from a row; `at(c)` is the source of column c."""
    if f.kind == "vec":
        return "(" + "".join(f"{at.format(f.column + j)}, " for j in range(f.width)) + ")"
    if f.kind == "bool":
        return f"{at.format(f.column)} != 0.0"
    if f.kind == "int":
        return f"int({at.format(f.column)})"
    return at.format(f.column)


def _compile(cls: type, name: str, source: str, inline: bool):
    namespace = {cls.__name__: cls, "inf": math.inf, "nan": math.nan}
    exec(compile(source, f"<telepass.sim.records: {name}>", "exec"), namespace)
    options = {**JIT, "cache": False}
    return njit(**options, inline="always" if inline else "never")(namespace[name])


def reader(cls: type, inline: bool = False):
    """Compiled `read(row, *arrays)` -> a `cls` record (arrays: its array fields, in order)."""
    name = f"{cls.__name__.lower()}_from_row"
    params = ", ".join(("r", *arrays(cls)))
    values = ", ".join(f.name if f.kind == "array" else _value(f, "r[{}]") for f in fields(cls))
    source = f"def {name}({params}):\n    return {cls.__name__}({values})\n"
    return _compile(cls, name, source, inline)


def batch_reader(cls: type, inline: bool = False):
    """Compiled `read(rows, arrays, lengths, i)`: record i of `stack(records)`."""
    name = f"{cls.__name__.lower()}_at"
    values, j = [], 0
    for f in fields(cls):
        if f.kind == "array":
            values.append(f"arrays[i, {j}, :lengths[i, {j}]]")
            j += 1
        else:
            values.append(_value(f, "rows[i, {}]"))
    source = (f"def {name}(rows, arrays, lengths, i):\n"
              f"    return {cls.__name__}({', '.join(values)})\n")
    return _compile(cls, name, source, inline)


def writer(cls: type, inline: bool = True):
    """Compiled `write(row, record)`: `to_row(record)` into `row`, in place."""
    if arrays(cls):
        raise TypeError(f"{cls.__name__} has array fields: they are not in its row")
    name = f"store_{cls.__name__.lower()}"
    lines = [f"def {name}(r, s):"]
    for f in fields(cls):
        if f.kind == "vec":
            lines += [f"    r[{f.column + j}] = s.{f.name}[{j}]" for j in range(f.width)]
        elif f.kind == "bool":
            lines.append(f"    r[{f.column}] = 1.0 if s.{f.name} else 0.0")
        else:
            lines.append(f"    r[{f.column}] = s.{f.name}")
    return _compile(cls, name, "\n".join(lines) + "\n", inline)


def replacer(cls: type, names: tuple[str, ...], inline: bool = True):
    """Compiled `replace(record, *values)`: a copy of `record` with `names` set to `values`."""
    for n in names:
        if n not in cls._fields:
            raise TypeError(f"{cls.__name__} has no field {n!r}")
    name = f"replace_{'_'.join(names)}"
    values = [n if n in names else f"s.{n}" for n in cls._fields]
    source = (f"def {name}(s, {', '.join(names)}):\n"
              f"    return {cls.__name__}({', '.join(values)})\n")
    return _compile(cls, name, source, inline)


def maker(cls: type, inline: bool = True):
    """Compiled `make(*required)`: a `cls` record of its fields without a default, in order,
    and every other field at its default."""
    name = f"new_{cls.__name__.lower()}"
    required = [n for n in cls._fields if n not in cls._field_defaults]
    values = [n if n in required else repr(cls._field_defaults[n]) for n in cls._fields]
    source = f"def {name}({', '.join(required)}):\n    return {cls.__name__}({', '.join(values)})\n"
    return _compile(cls, name, source, inline)


def columns(source: type | tuple[str, ...], name: str | None = None):
    """Each field's first column by name (a record's row, or a tuple of column names: "."
    becomes "_"), as a NamedTuple of ints that compiled code reads as constants."""
    if isinstance(source, type):
        layout = [(f.name, f.column) for f in fields(source) if f.width]
        name = name or f"{source.__name__}Columns"
    else:
        layout = [(n.replace(".", "_"), i) for i, n in enumerate(source)]
    cols = namedtuple(name or "Columns", [n for n, _ in layout], module=__name__)
    return cols(*(c for _, c in layout))
