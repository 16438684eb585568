"""Atomic writes and checked reads (practicecli/results/files.py)."""

from __future__ import annotations

import hashlib
import json
import os

import pandas as pd
import pyarrow as pa
import pytest

from practicecli.errors import RunFailure
from practicecli.results import files


def test_a_failed_write_leaves_the_old_file_and_no_partial_one(tmp_path):
    path = tmp_path / "x.json"
    files.write_json(path, {"a": 1})
    with pytest.raises(ZeroDivisionError), files.atomic_path(path) as tmp:
        tmp.write_text('{"a": 2')  # half a file, then the writer dies
        raise ZeroDivisionError
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]  # the partial one is gone


def test_a_killed_writers_leftovers_are_removed(tmp_path):
    (tmp_path / "keep.json").write_text("{}")
    for name in (".x.json.tmp123", ".episodes.parquet.tmp9", ".notes.tmpX", ".tmp5"):
        (tmp_path / name).write_text("half")
    gone = sorted(p.name for p in files.remove_partial_files(tmp_path))
    assert gone == [".episodes.parquet.tmp9", ".x.json.tmp123"]
    # not a partial write's name (no pid, or no file it would become): left alone
    assert sorted(p.name for p in tmp_path.iterdir()) == [".notes.tmpX", ".tmp5", "keep.json"]


def test_the_temporary_a_write_goes_through_is_the_name_partial_target_reads(tmp_path):
    path = tmp_path / "_checkpoint.pt"
    with files.atomic_path(path) as tmp:
        assert tmp.name == f"._checkpoint.pt.tmp{os.getpid()}"
        assert files.partial_target(tmp.name) == "_checkpoint.pt"
        tmp.write_bytes(b"x")
    assert files.partial_target("._checkpoint.pt.tmp") is None  # no pid: not ours


def test_tables_round_trip_and_a_corrupt_one_is_one_line(tmp_path):
    schema = pa.schema([("episode", pa.int64()), ("return", pa.float64())])
    path = tmp_path / "t.parquet"
    files.write_table(path, [{"episode": 0, "return": -3.5}, {"episode": 1, "return": 2.0}], schema)
    df = files.read_parquet(path)
    assert df.to_dict("list") == {"episode": [0, 1], "return": [-3.5, 2.0]}
    files.write_frame(tmp_path / "f.parquet", pd.DataFrame({"a": [1]}))
    assert files.read_parquet(tmp_path / "f.parquet")["a"].tolist() == [1]
    path.write_bytes(path.read_bytes()[:20])
    with pytest.raises(RunFailure, match="corrupt parquet file") as err:
        files.read_parquet(path)
    assert "\n" not in str(err.value)
    with pytest.raises(RunFailure, match="missing"):
        files.read_parquet(tmp_path / "none.parquet")


def test_checksums_are_sha256(tmp_path):
    data = b"practice" * 1000
    (tmp_path / "b").write_bytes(data)
    want = hashlib.sha256(data).hexdigest()
    assert files.checksum(data) == want
    assert files.file_checksum(tmp_path / "b", chunk=7) == want  # chunked reads agree
