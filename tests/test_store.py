"""The results store (practicecli/results/store.py): run directories, the run lock, manifests,
the schema guard, and the layout that `pandas.read_parquet(<store>/runs)` relies on."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from practicecli.errors import RunFailure, UsageError
from practicecli.results import files, store
from practicecli.specs.profiles import resolve


def test_the_lock_is_exclusive_across_processes_and_names_its_holder(tmp_path):
    run = tmp_path / "run"
    mine = store.RunLock(run)
    assert mine.acquire()
    holder = store.RunLock(run).holder()
    assert holder is not None and holder["pid"] == os.getpid()
    code = (
        "import sys; from pathlib import Path; from practicecli.results.store import RunLock; "
        "print(RunLock(Path(sys.argv[1])).acquire())"
    )
    other = subprocess.run([sys.executable, "-c", code, str(run)], capture_output=True, text=True)
    assert other.stdout.strip() == "False"  # flock: another process cannot take it
    mine.release()
    assert store.RunLock(run).holder() is None
    other = subprocess.run([sys.executable, "-c", code, str(run)], capture_output=True, text=True)
    assert other.stdout.strip() == "True"  # and the kernel released it when that one exited


def test_a_newer_schema_is_refused_and_a_file_is_not_a_store(tmp_path):
    s = store.Store(tmp_path / "r")
    s.ensure_writable()
    assert json.loads((s.root / "store.json").read_text())["schema_version"] == 1
    files.write_json(s.root / "store.json", {"schema_version": store.SCHEMA_VERSION + 1})
    with pytest.raises(RunFailure, match="newer practicecli"):
        s.check_schema()
    (tmp_path / "f").write_text("x")
    with pytest.raises(UsageError, match="is a file, not a directory"):
        store.Store(tmp_path / "f").ensure_writable()


def test_read_parquet_of_runs_reads_episode_rows_only(tmp_path):
    """Step logs, manifests and checkpoints start with `_`: pyarrow's discovery skips
    them, so the runs folder reads as the episode rows of every run."""
    s = store.Store(tmp_path / "r")
    s.ensure_writable()
    spec = resolve("maze8", "base", "smoke", None, "literal")
    for seed in (0, 1):
        run = s.run_dir(spec, seed)
        row = {"env": "maze8", "method": "base", "config_hash": spec.config_hash,
               "seed": seed, "episode": 0, "env_step": 7, "env_interactions": 7,
               "return": 3.0, "length": 7, "epsilon": 1.0, "phase": 0, "terminated": True,
               "reading": "literal", "kind": "train"}  # fmt: skip

        step = {"kind": "rl", "phase": 0, "env_step": 7, "grad_step": 1, "loss": 0.5,
                "epsilon": 1.0}  # fmt: skip
        run.write_rows([row], [step])
        run.record(store.Manifest(run.name, "maze8", "base", spec.config_hash, seed, "done"))
    df = pd.read_parquet(s.runs)
    assert len(df) == 2 and sorted(df["seed"]) == [0, 1] and "loss" not in df.columns
    assert [m.run_id for m in s.manifests()] == sorted(p.name for p in s.runs.iterdir())
    assert s.run_dir(spec, 1).name == f"maze8-base-{spec.config_hash}-s1"


def test_a_manifest_reads_back_what_was_written_and_keeps_unknown_keys(tmp_path):
    d = store.RunDir(tmp_path / "maze8-base-abc-s0")
    m = store.Manifest("maze8-base-abc-s0", "maze8", "base", "abc", 0, "running",
                       checkpoint_stats={"bytes": 10.0, "seconds": 0.5})  # fmt: skip
    d.record(m)
    raw = json.loads(d.manifest_path.read_text())
    assert raw["last_checkpoint"] == {"bytes": 10.0, "seconds": 0.5}  # the JSON key
    assert "checkpoint_stats" not in raw and "dir" not in raw and "extra" not in raw
    raw["added_later"] = [1, 2]  # a key a newer version wrote
    files.write_json(d.manifest_path, raw)
    back = d.manifest()
    assert back is not None and back.dir == d.path
    assert back == store.Manifest.from_json(raw)  # `dir` is not compared
    assert back.checkpoint_stats == {"bytes": 10.0, "seconds": 0.5}
    assert back.extra == {"added_later": [1, 2]} and back.to_json() == raw


def test_an_old_manifest_reads_as_literal_and_a_truncated_one_is_corrupt(tmp_path):
    old = {"run_id": "r", "env": "maze8", "method": "base", "config_hash": "h", "seed": 1,
           "status": "done", "reading": None}  # fmt: skip
    m = store.Manifest.from_json(old)
    assert (m.reading, m.profile, m.wall_s, m.episodes) == ("literal", "?", 0.0, 0)
    d = store.RunDir(tmp_path / "r")
    files.write_json(d.manifest_path, {"run_id": "r", "status": "done"})
    with pytest.raises(RunFailure, match=r"corrupt manifest \(no env, method, config_hash, seed\)"):
        d.manifest()
    d.manifest_path.write_text("{not json")
    with pytest.raises(RunFailure, match="not valid JSON"):
        d.manifest()


def test_a_spec_is_built_once_per_text_and_a_changed_or_broken_one_is_read_anew(tmp_path):
    """A report reads every manifest once per run key: the same spec text gives the same
    (frozen) spec object, a changed text its own spec, and a spec this version cannot
    build stays a corrupt manifest on every read."""
    from practicecli.specs.config import to_dict

    spec = resolve("maze8", "one-step", "smoke")
    base = {"run_id": "r", "env": "maze8", "method": "one-step", "config_hash": "h",
            "seed": 0, "status": "done", "spec": to_dict(spec)}  # fmt: skip
    a, b = store.Manifest.from_json(base), store.Manifest.from_json(json.loads(json.dumps(base)))
    assert a.spec == spec and a.spec is b.spec
    changed = json.loads(json.dumps(base))
    changed["spec"]["dqn"]["lr"] = 0.5
    c = store.Manifest.from_json(changed)
    assert c.spec is not None and c.spec.dqn.lr == 0.5 and a.spec.dqn.lr == spec.dqn.lr
    broken = json.loads(json.dumps(base))
    broken["spec"]["env"] = 5  # not a table
    for _ in range(2):
        with pytest.raises(RunFailure, match=r"corrupt manifest \(its spec: "):
            store.Manifest.from_json(broken, tmp_path)


# -- where a run ran ------------------------------------------------------------------------


def test_a_cpu_is_named_with_the_flags_that_change_kernel_speed():
    from practicecli.results.provenance import describe_cpu

    assert describe_cpu("AMD EPYC", frozenset({"fma", "avx2", "sse4_2"})) == "AMD EPYC (AVX2)"
    xeon = frozenset({"avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16"})
    assert describe_cpu("Intel Xeon", xeon) == "Intel Xeon (AVX2, AVX-512, AVX-512 bf16, AMX)"
    assert describe_cpu("Apple M2", frozenset()) == "Apple M2"


def test_a_resumed_runs_wall_time_splits_by_session():
    from practicecli.results.provenance import sessions_with_wall

    two = [
        {"cpu": "Intel Xeon (AVX2, AMX)", "started": "t0", "wall_s_before": 0.0},
        {"cpu": "AMD EPYC (AVX2)", "started": "t1", "wall_s_before": 1234.5},
    ]
    got = sessions_with_wall(two, 2000.0)
    assert [s["wall_s"] for s in got] == [1234.5, 765.5]
    assert got[1]["cpu"] == "AMD EPYC (AVX2)" and "wall_s" not in two[0]  # a copy
    three = [*got, {"cpu": "Intel Xeon (AVX2, AMX)", "started": "t2", "wall_s_before": 2000.0}]
    m = store.Manifest.from_json(
        {"run_id": "r", "env": "maze8", "method": "base", "config_hash": "h", "seed": 0,
         "status": "done", "sessions": sessions_with_wall(three, 2100.0)}
    )  # fmt: skip
    assert m.cpus() == ["Intel Xeon (AVX2, AMX)", "AMD EPYC (AVX2)"]
    assert [s["wall_s"] for s in m.sessions] == [1234.5, 765.5, 100.0]
    old = store.Manifest.from_json(  # written before sessions were recorded
        {"run_id": "r", "env": "maze8", "method": "base", "config_hash": "h", "seed": 0,
         "status": "done"}
    )  # fmt: skip
    assert old.sessions == [] and old.cpus() == []
