"""A flattened log as CSV: the same columns as the Parquet file, floats repr-exact.

The first row names the columns (the naming rule of :mod:`stc.app.export.table`). A float is
written as Python's shortest round-trip ``repr`` (``0.1``, ``1e-300``, ``nan``, ``inf``,
``-inf``), so a reader that parses floats correctly gets the same bits back: polars does, and
so does pandas 3 by default (pandas < 3 needs ``float_precision="round_trip"``).
An int is written without a decimal point, a bool as ``true``/``false``, a string as it is
(quoted when it must be); a missing value is an empty cell. The header of the log, which a CSV
has no place for, goes to the sidecar ``<name>.header.json`` (the Parquet file's metadata).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from stc.app.export.parquet import export_metadata
from stc.app.export.table import Table


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_csv(table: Table, path: Path) -> Path:
    """Write ``table`` to ``path`` (``.csv``); its header goes to ``<stem>.header.json``."""
    with open(path, "w", encoding="utf-8", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(table.names())
        cells = [[_cell(v) for v in c.values] for c in table.columns]
        writer.writerows(zip(*cells, strict=True))
    return path


def sidecar_path(path: Path) -> Path:
    return path.with_name(path.name.removesuffix(".csv") + ".header.json")


def sidecar(table: Table) -> str:
    """The sidecar's text: the export metadata, each value decoded (plain JSON)."""
    meta = {k: json.loads(v) for k, v in export_metadata(table).items()}
    meta["columns"] = {c.name: c.kind for c in table.columns}
    return json.dumps(meta, indent=2) + "\n"
