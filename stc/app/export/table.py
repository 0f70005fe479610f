"""Tick-log records flattened to a table: one column per scalar and per vector component.

The naming rule (one rule, for every log): a top-level key is its column's name; a list
element appends ``[i]`` and a dict entry appends ``.key``, recursively. So ``t``, ``status``,
``q[0]`` .. ``q[6]``, ``link_points[2][1]`` (a list of lists), ``gains.k[2]`` (a dict of
lists). Columns come in the order they first appear, ``t`` first.

Each column has one kind, from the values the ticks logged in it:

* ``float`` (float64): floats, or floats mixed with ints (ints converted, exactly: an int beyond
  2**53 is an error). The values are the very float64 that ``read_log`` returns: NaN stays NaN.
* ``int`` (int64): only ints. ``bool``: only booleans. ``str``: only strings (e.g. ``status``).
* a column empty in every tick (every value ``null``) is ``float``, all missing.

A tick that lacks a column's value (the key absent, a JSON ``null``, or a vector shorter than at
another tick) has a *missing* value there (Arrow null, an empty CSV cell), never a NaN and never a
truncated row: a vector whose length changes between ticks gets the columns of its longest
length. Values of two kinds in one column (a string at one tick, a number at another) are an
:class:`~stc.errors.InputValueError` naming the column.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from stc.errors import InputValueError

KINDS = ("float", "int", "bool", "str")
_EXACT_INT = 2**53  # ints up to this magnitude are exact as float64


@dataclass
class Column:
    """One column: its name, its kind (one of :data:`KINDS`) and one value per tick (``None``
    where the tick has none)."""

    name: str
    kind: str
    values: list


@dataclass
class Table:
    """The flattened records of one log, with the log's header and its file name."""

    header: dict
    columns: list[Column]
    source: str
    rows: int = field(default=0)

    def names(self) -> list[str]:
        return [c.name for c in self.columns]


def _flatten(value, name: str, out: dict, where: str) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(v, f"{name}.{k}", out, where)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _flatten(v, f"{name}[{i}]", out, where)
    else:
        if name in out:  # a key like "a.b" beside {"a": {"b": ...}}: two fields, one name
            raise InputValueError(f"{where}: two fields flatten to the column name {name!r}")
        out[name] = value


def flatten_record(record: dict, where: str = "record") -> dict:
    """``{column name: scalar}`` of one record, by the naming rule."""
    out: dict = {}
    for key, value in record.items():
        _flatten(value, str(key), out, where)
    return out


def _kind_of(value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "str"
    raise InputValueError(f"unexpected value {value!r} of type {type(value).__name__}")


def _column_kind(name: str, values: list, source: str) -> str:
    kinds = {_kind_of(v) for v in values if v is not None}
    if not kinds:
        return "float"
    if len(kinds) == 1:
        return kinds.pop()
    if kinds == {"int", "float"}:
        return "float"
    raise InputValueError(
        f"{source}: column {name!r} holds values of kinds {sorted(kinds)} at different ticks; "
        "a column has one kind"
    )


def _coerce(name: str, kind: str, values: list, source: str) -> list:
    if kind == "float":
        out = []
        for v in values:
            if isinstance(v, int) and abs(v) > _EXACT_INT:
                raise InputValueError(
                    f"{source}: column {name!r}: int {v} among floats is not exact as float64"
                )
            out.append(float(v) if isinstance(v, int) else v)
        return out
    if kind == "int":
        for v in values:
            if v is not None and not -(2**63) <= v < 2**63:
                raise InputValueError(f"{source}: column {name!r}: int {v} does not fit int64")
    return values


def to_table(header: dict, records: list[dict], source: str) -> Table:
    """The records of one log as columns (see the module's naming and kind rules)."""
    flat = [flatten_record(r, f"{source} tick {i}") for i, r in enumerate(records)]
    names: dict[str, None] = {"t": None} if any("t" in f for f in flat) else {}
    for f in flat:
        names.update(dict.fromkeys(f))
    columns = []
    for name in names:
        values = [f.get(name) for f in flat]
        kind = _column_kind(name, values, source)
        columns.append(Column(name, kind, _coerce(name, kind, values, source)))
    return Table(header=header, columns=columns, source=source, rows=len(records))
