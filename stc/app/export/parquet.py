"""A flattened log as Parquet (pyarrow): one column per field, the header in the metadata.

Column types follow the table's kinds: ``float`` -> float64, ``int`` -> int64, ``bool`` ->
bool, ``str`` -> string; every column is nullable (a missing value is a null, a logged NaN a
NaN). The file's key-value metadata holds ``stc.header`` (the log's header, JSON) and
``stc.export`` (the source log's name, the naming rule's version, the stc version, JSON).
pandas (``pd.read_parquet``) and polars (``pl.read_parquet``) read it as it is.
"""

from __future__ import annotations

import json
from pathlib import Path

from stc import __version__
from stc.app.export.table import Table
from stc.errors import require_extra

#: the version of the naming rule (``q[0]``, ``gains.k[2]``): a reader can check it
NAMING = "stc-columns/1"


def _pyarrow():
    pa = require_extra("pyarrow", "export", "stc export --format parquet")
    return pa, require_extra("pyarrow.parquet", "export", "stc export --format parquet")


def export_metadata(table: Table) -> dict[str, str]:
    """The key-value metadata every export carries (Parquet; the CSV's sidecar)."""
    return {
        "stc.header": json.dumps(table.header),
        "stc.export": json.dumps(
            {"source": table.source, "naming": NAMING, "rows": table.rows, "stc": __version__}
        ),
    }


def arrow_table(table: Table):
    """The table as a ``pyarrow.Table`` with the export metadata."""
    pa, _ = _pyarrow()
    types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}
    # from_pandas=False (the default): a NaN stays a NaN, only None becomes a null
    arrays = [pa.array(c.values, type=types[c.kind]) for c in table.columns]
    schema = pa.schema(
        [pa.field(c.name, types[c.kind], nullable=True) for c in table.columns],
        metadata=export_metadata(table),
    )
    return pa.Table.from_arrays(arrays, schema=schema)


def write_parquet(table: Table, path: Path) -> Path:
    """Write ``table`` to ``path`` (zstd-compressed Parquet)."""
    _, pq = _pyarrow()
    pq.write_table(arrow_table(table), path, compression="zstd")
    return path
