"""``stc export``: a run folder's logs as Parquet, CSV and MCAP, the values bitwise."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import polars as pl
import pyarrow.parquet as pq
import pytest
from mcap.reader import make_reader

from sim.record import RunLog, TornRecordWarning, read_log
from stc.app.cli import main
from stc.app.export import export_run
from stc.app.export.mcap_ import topic_of
from stc.app.export.table import flatten_record
from stc.app.outdir import locked
from stc.errors import ConfigError, InputValueError

ROOT = Path(__file__).resolve().parents[1]
ALL = ["--format", "parquet", "--format", "csv", "--format", "mcap"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    config = ROOT / "examples" / "configs" / "polishing_sawyer.toml"
    sets = ["scenario.duration_s=0.3", "compare.closed_loop=[]", "compare.replay=[]"]
    assert (
        main(["run", str(config), *[a for s in sets for a in ("--set", s)], "--out", str(out)]) == 0
    )
    assert main(["export", str(out), *ALL]) == 0  # default --out: RUN_DIR/export
    return out


def _expected(path: Path) -> tuple[dict, list[dict], list[str]]:
    header, records = read_log(path)
    flat = [flatten_record(r) for r in records]
    return header, flat, list(dict.fromkeys(k for f in flat for k in f))


def _same(column: np.ndarray, values: list) -> bool:
    """The column holds exactly ``values``: same dtype family, floats compared on their bits."""
    if isinstance(values[0], str):
        return list(column) == values
    if isinstance(values[0], float):
        ref = np.array(values, dtype=np.float64)
        return column.dtype == np.float64 and np.array_equal(
            column.view(np.int64), ref.view(np.int64)
        )
    return column.dtype == np.int64 and np.array_equal(column, np.array(values, dtype=np.int64))


def _check_tables(run_dir: Path, readers: dict) -> None:
    for log, name in (("pinv.runlog.jsonl", "pinv"), ("pinv.timing.jsonl", "pinv.timing")):
        _, flat, names = _expected(run_dir / log)
        assert names[0] == "t" and len(flat) == 15  # 0.3 s at Ts = 0.02
        for reader, read in readers.items():
            frame = read(name)
            assert list(frame.columns) == names, reader
            for n in names:
                assert _same(np.asarray(frame[n].to_numpy()), [f[n] for f in flat]), (reader, n)


def test_parquet_reads_bitwise_in_pandas_and_polars(run_dir):
    ex = run_dir / "export"
    _check_tables(
        run_dir,
        {
            "pandas": lambda n: pd.read_parquet(ex / f"{n}.parquet"),
            "polars": lambda n: pl.read_parquet(ex / f"{n}.parquet"),
        },
    )
    names = pq.read_schema(ex / "pinv.parquet").names
    assert {"q[0]", "q[6]", "wrench[5]", "status", "ranks[2]"} <= set(names)
    meta = pq.read_schema(ex / "pinv.parquet").metadata
    assert json.loads(meta[b"stc.header"]) == read_log(run_dir / "pinv.runlog.jsonl")[0]
    assert json.loads(meta[b"stc.export"])["source"] == "pinv.runlog.jsonl"


def test_csv_reads_back_bitwise(run_dir):
    ex = run_dir / "export"
    _check_tables(
        run_dir,
        {
            "pandas": lambda n: pd.read_csv(ex / f"{n}.csv"),
            "polars": lambda n: pl.read_csv(ex / f"{n}.csv"),
        },
    )
    side = json.loads((ex / "pinv.header.json").read_text())
    assert side["stc.header"]["scenario"] == "polishing" and side["columns"]["status"] == "str"


def test_mcap_has_one_topic_per_group_and_t_as_log_time(run_dir):
    _, records = read_log(run_dir / "pinv.runlog.jsonl")
    _, timing = read_log(run_dir / "pinv.timing.jsonl")
    expected = {topic_of(k) for r in records for k in r if k != "t"}
    assert expected == {"/joints", "/wrench", "/plant", "/solve", "/sliding", "/gains", "/task"}
    counts: dict[str, int] = {}
    with open(run_dir / "export" / "pinv.mcap", "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            assert schema.name == "stc." + channel.topic.strip("/")
            data = json.loads(message.data)
            k = message.sequence
            assert data["t"] == records[k]["t"]
            assert message.log_time == message.publish_time == round(records[k]["t"] * 1e9)
            for key, value in data.items():  # the record's values, keys on their topic
                assert key == "t" or topic_of(key) == channel.topic
                assert value == {**records[k], **timing[k]}[key]
            if channel.topic == "/solve":
                assert data["solve_us"] == timing[k]["solve_us"]  # the timing log, merged in
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        header = {m.name: m.metadata for m in reader.iter_metadata()}["stc.header"]
    assert counts == dict.fromkeys(expected, len(records))
    assert json.loads(header["json"]) == read_log(run_dir / "pinv.runlog.jsonl")[0]
    assert header["scenario"] == "polishing" and header["Ts"] == "0.02"


def _log(folder: Path, records: list[dict], name: str = "x") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    with RunLog(folder / f"{name}.runlog.jsonl", {"scenario": "unit", "resolver": "x"}) as log:
        for r in records:
            log.write(r)
    return folder


ODD = [  # a vector that grows, a NaN, an int, a bool, a nested dict, a key no group knows
    {"t": 0.0, "q": [0.1, math.nan], "ranks": [3], "ok": True, "gains": {"k": [1.5]}, "zz": 1},
    {"t": 0.01, "q": [0.2, -0.0, 7.0], "ranks": [3, 2], "ok": False, "gains": {"k": [2.5]}},
]


def test_a_vector_that_changes_length_is_padded_with_missing_not_truncated(tmp_path):
    src = _log(tmp_path / "run", ODD)
    export_run(src, tmp_path / "out", ["parquet", "csv", "mcap"])
    table = pq.read_table(tmp_path / "out" / "x.parquet")
    first_seen = ["t", "q[0]", "q[1]", "ranks[0]", "ok", "gains.k[0]", "zz", "q[2]", "ranks[1]"]
    assert table.column_names == first_seen
    col = table.to_pydict()
    assert math.isnan(col["q[1]"][0]) and math.copysign(1, col["q[1]"][1]) < 0  # NaN, -0.0 kept
    assert col["q[2]"] == [None, 7.0] and col["ranks[1]"] == [None, 2]  # missing, not NaN
    assert str(table.schema.field("ranks[0]").type) == "int64"
    assert str(table.schema.field("ok").type) == "bool" and col["zz"] == [1, None]
    back = pl.read_csv(tmp_path / "out" / "x.csv")
    assert back["q[2]"].to_list() == [None, 7.0] and back["ok"].to_list() == [True, False]
    with open(tmp_path / "out" / "x.mcap", "rb") as fh:
        msgs = [(c.topic, json.loads(m.data)) for _, c, m in make_reader(fh).iter_messages()]
    assert ("/other", {"t": 0.0, "ok": True, "zz": 1}) in msgs  # unknown keys: on /other
    assert ("/joints", {"t": 0.0, "q": [0.1, None]}) in msgs  # JSON has no NaN: null


def test_errors_are_typed(tmp_path):
    src = _log(tmp_path / "run", ODD)
    with pytest.raises(ConfigError, match="--format") as exc:
        export_run(src, tmp_path / "out", ["hdf5"])
    assert exc.value.key == "--format"
    (tmp_path / "bare").mkdir()
    with pytest.raises(InputValueError, match="no run log"):
        export_run(tmp_path / "bare", tmp_path / "o2", ["csv"])
    with pytest.raises(InputValueError, match="not a folder"):
        export_run(tmp_path / "nope", tmp_path / "o2", ["csv"])
    with pytest.raises(InputValueError, match="no tick"):
        export_run(_log(tmp_path / "empty", []), tmp_path / "o2", ["parquet"])
    mixed = [{"t": 0.0, "status": "solved"}, {"t": 0.01, "status": 3}]
    with pytest.raises(InputValueError, match="'status'"):
        export_run(_log(tmp_path / "mixed", mixed), tmp_path / "o2", ["parquet"])
    corrupt = _log(tmp_path / "corrupt", ODD)
    path = corrupt / "x.runlog.jsonl"
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], lines[1][:20], lines[2]]) + "\n")
    with pytest.raises(InputValueError, match="corrupt"):
        export_run(corrupt, tmp_path / "o2", ["csv"])
    # the command line: exit 2, and no RUN_DIR/export made for a folder that is not a run's
    assert main(["export", str(tmp_path / "bare"), "--format", "csv"]) == 2
    assert not (tmp_path / "bare" / "export").exists()
    assert main(["export", str(src), "--format", "xlsx"]) == 2


def test_a_torn_last_record_is_skipped_with_a_warning(tmp_path):
    src = _log(tmp_path / "run", ODD)
    path = src / "x.runlog.jsonl"
    path.write_text(path.read_text() + '{"t": 0.02, "q": [0.')
    with pytest.warns(TornRecordWarning):
        export_run(src, tmp_path / "out", ["parquet"])
    assert pq.read_table(tmp_path / "out" / "x.parquet").num_rows == 2


def test_a_folder_being_written_is_refused(tmp_path):
    src = _log(tmp_path / "run", ODD)
    with locked(src), pytest.raises(InputValueError, match="being written"):
        export_run(src, tmp_path / "out", ["csv"])
    export_run(src, tmp_path / "out", ["csv"])  # once the writer has ended
