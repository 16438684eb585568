"""The rows a run writes, and its counters: typed, each row owning its schema."""

from __future__ import annotations

import pandas as pd
import pyarrow as pa

from practicecli.results.rows import Counters, EpisodeRow, StepRow

# The columns of episodes.parquet as banked since the first runs (docs/methods.md).
EPISODE_COLUMNS = [
    "env", "method", "config_hash", "seed", "episode", "env_step", "env_interactions",
    "return", "length", "epsilon", "phase", "terminated", "reading", "kind",
]  # fmt: skip


def test_an_episode_row_owns_its_schema_and_its_record_names_the_columns():
    assert EpisodeRow.columns() == EPISODE_COLUMNS
    assert EpisodeRow.SCHEMA.field("return").type == pa.float64()
    assert EpisodeRow.SCHEMA.field("terminated").type == pa.bool_()
    row = EpisodeRow("maze8", "base", "h", 0, 3, 40, 240, -12.0, 14, 0.5, 0, True,
                     "literal", "train")  # fmt: skip
    rec = row.record()
    assert list(rec) == EPISODE_COLUMNS and rec["return"] == -12.0
    table = pa.Table.from_pylist([rec], schema=EpisodeRow.SCHEMA)
    assert table.column("env_interactions").to_pylist() == [240]
    assert set(EpisodeRow.docs()) == set(EPISODE_COLUMNS)


def test_a_step_row_and_rows_written_before_a_column_existed():
    assert StepRow.columns() == ["kind", "phase", "env_step", "grad_step", "loss", "epsilon"]
    assert StepRow("rl", 1, 40, 2, 0.25, 0.9).record()["loss"] == 0.25
    old = pd.DataFrame({"episode": [0, 1], "return": [-1.0, 2.0]})
    got = EpisodeRow.backfill(old)
    assert got["reading"].tolist() == ["literal"] * 2 and got["kind"].tolist() == ["train"] * 2


def test_counters_read_any_manifests_counters_and_charge_a_phase():
    c = Counters.from_json({"episode": 4, "phase_wall_s": None, "from_the_future": 1})
    assert c == Counters(episode=4)
    assert Counters.from_json(None) == Counters()

    class Collect: ...

    class Train: ...

    mark = c.charge([Collect(), Train()], now=12.5, since=10.0)
    assert mark == 12.5 and c.phase_wall_s == {"collect": 2.5}
    c.phase = 1
    c.charge([Collect(), Train()], now=13.0, since=12.5)
    assert c.phase_wall_s == {"collect": 2.5, "train": 0.5}
    copy = c.copy()
    copy.phase_wall_s["train"] = 99.0
    assert c.phase_wall_s["train"] == 0.5  # a manifest's copy does not share the dict
