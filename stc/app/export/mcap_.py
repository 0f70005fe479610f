"""A run as MCAP (Foxglove, PlotJuggler): one topic per signal group, JSON messages.

One file per resolver label: the tick log's records, with the timing log's fields (``solve_us``)
merged into the tick of the same ``t``. Every record becomes one message per topic that has a
key in it: ``{"t": t, key: value, ...}`` with the record's own values (vectors stay arrays), on
the topic of :func:`topic_of`:

========== ==========================================================================
topic      keys (first match wins)
========== ==========================================================================
/joints    q, qd, qdd, cmd, q_norm, qd_d
/wrench    wrench, f_n
/solve     status, residuals, ranks, failed_level, failed_substeps, solve_us, j_cond,
           basis_jump
/gains     gain, gains, k, k_active
/task      pose, pose_ref, tool_pose, p, p_ref, p_ref_star, o_ref, pd_d, pd_cmd, pd_meas,
           d, d_dot, n, v_n, tip_error, offset_m, lambda, lambda_dot, theta_hat, link_points
/mode      mode, stage, target, pass, phase
/sliding   band, f_sa, u_sa_min, f_pc, f_rr, delta_ap_mm; any key starting ``sigma`` or
           ``phi``; ``active`` and any key ending ``_active``
/plant     any key starting ``x_`` (the plant's extras)
/other     every other key: nothing is dropped
========== ==========================================================================

Message ``log_time`` = ``publish_time`` = ``round(t * 1e9)`` ns, ``sequence`` = the tick's
index. Each topic's JSON Schema (``jsonschema`` encoding, schema name ``stc.<topic>``) is
inferred from the values logged on it. JSON has no NaN or Infinity (Foxglove's parser rejects
them), so a non-finite float is a ``null`` in a message: the MCAP file is for looking, the Parquet
and CSV files carry the exact values. The log's header is the MCAP metadata record
``stc.header`` (each header key, strings as they are and other values as JSON, plus ``json``:
the whole header).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from stc.errors import InputValueError, require_extra

TOPICS = {
    "/joints": ("q", "qd", "qdd", "cmd", "q_norm", "qd_d"),
    "/wrench": ("wrench", "f_n"),
    "/solve": ("status", "residuals", "ranks", "failed_level", "failed_substeps", "solve_us")
    + ("j_cond", "basis_jump"),
    "/gains": ("gain", "gains", "k", "k_active"),
    "/task": ("pose", "pose_ref", "tool_pose", "p", "p_ref", "p_ref_star", "o_ref", "pd_d")
    + ("pd_cmd", "pd_meas", "d", "d_dot", "n", "v_n", "tip_error", "offset_m", "lambda")
    + ("lambda_dot", "theta_hat", "link_points"),
    "/mode": ("mode", "stage", "target", "pass", "phase"),
    "/sliding": ("band", "f_sa", "u_sa_min", "f_pc", "f_rr", "delta_ap_mm", "active"),
}
_BY_KEY = {key: topic for topic, keys in TOPICS.items() for key in keys}
OTHER = "/other"


def topic_of(key: str) -> str:
    """The topic of a record key (the module's table)."""
    if key in _BY_KEY:
        return _BY_KEY[key]
    if key.startswith(("sigma", "phi")) or key.endswith("_active"):
        return "/sliding"
    if key.startswith("x_"):
        return "/plant"
    return OTHER


def _finite(value):
    """``value`` with every non-finite float a ``None`` (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    return value


def _types(value) -> dict:
    """A JSON Schema of one value."""
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int):
        return {"type": "integer"}
    if isinstance(value, float):
        return {"type": ["number", "null"]}  # null: a non-finite float
    if isinstance(value, str):
        return {"type": "string"}
    if value is None:
        return {"type": "null"}
    if isinstance(value, list):
        items: dict = {}
        for v in value:
            items = _merge(items, _types(v))
        return {"type": "array", "items": items} if items else {"type": "array"}
    props = {str(k): _types(v) for k, v in value.items()}
    return {"type": "object", "properties": props}


def _merge(a: dict, b: dict) -> dict:
    """The schema of values of schema ``a`` or ``b`` (a small union: types, items, props)."""
    if not a or not b:
        return a or b
    ta = set(a["type"] if isinstance(a["type"], list) else [a["type"]])
    tb = set(b["type"] if isinstance(b["type"], list) else [b["type"]])
    types = ta | tb
    if "number" in types:
        types.discard("integer")
    out: dict = {"type": sorted(types)[0] if len(types) == 1 else sorted(types)}
    if "items" in a or "items" in b:
        out["items"] = _merge(a.get("items", {}), b.get("items", {}))
    if "properties" in a or "properties" in b:
        pa, pb = a.get("properties", {}), b.get("properties", {})
        out["properties"] = {
            k: _merge(pa.get(k, {}), pb.get(k, {})) for k in dict.fromkeys([*pa, *pb])
        }
    return out


def log_time_ns(t, where: str) -> int:
    if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0:
        raise InputValueError(f"{where}: 't' must be a finite time >= 0 s for MCAP, got {t!r}")
    return round(t * 1e9)


def group(record: dict) -> dict[str, dict]:
    """``{topic: message}`` of one record; every message starts with the record's ``t``."""
    out: dict[str, dict] = {}
    for key, value in record.items():
        if key != "t":
            out.setdefault(topic_of(key), {"t": record.get("t")})[key] = value
    return out


def merge_timing(records: list[dict], timing: list[dict], source: str) -> list[dict]:
    """The tick records with the timing record of the same ``t`` merged in; timing records of a
    ``t`` with no tick record (none, in logs of ``run_loop``) are kept as records of their own."""
    by_t = {r.get("t"): r for r in timing}
    merged = []
    for r in records:
        extra = by_t.pop(r.get("t"), {})
        clash = sorted((set(extra) - {"t"}) & set(r))
        if clash:
            raise InputValueError(f"{source}: keys {clash} are in both the tick and timing logs")
        merged.append({**r, **{k: v for k, v in extra.items() if k != "t"}})
    merged.extend(by_t.values())
    return merged


def write_mcap(header: dict, records: list[dict], path: Path, source: str) -> dict[str, int]:
    """Write the records to ``path``; returns the number of messages per topic."""
    Writer = require_extra("mcap.writer", "export", "stc export --format mcap").Writer
    messages = []
    schemas: dict[str, dict] = {}
    for i, record in enumerate(records):
        ns = log_time_ns(record.get("t"), f"{source} tick {i}")
        for topic, msg in group(record).items():
            messages.append((topic, ns, i, msg))
            schemas[topic] = _merge(schemas.get(topic, {}), _types(msg))
    counts: dict[str, int] = {}
    with open(path, "wb") as fh:
        writer = Writer(fh)
        writer.start(profile="", library=f"stc export ({source})")
        channels = {}
        for topic, schema in schemas.items():
            doc = {"title": f"stc.{topic.strip('/')}", **schema, "required": ["t"]}
            sid = writer.register_schema(
                name=doc["title"], encoding="jsonschema", data=json.dumps(doc).encode()
            )
            channels[topic] = writer.register_channel(
                topic=topic, message_encoding="json", schema_id=sid
            )
        for topic, ns, i, msg in messages:
            data = json.dumps(_finite(msg), allow_nan=False, separators=(",", ":")).encode()
            writer.add_message(channels[topic], log_time=ns, data=data, publish_time=ns, sequence=i)
            counts[topic] = counts.get(topic, 0) + 1
        meta = {k: v if isinstance(v, str) else json.dumps(v) for k, v in header.items()}
        writer.add_metadata("stc.header", {**meta, "json": json.dumps(header)})
        writer.finish()
    return counts
