"""practice verify: the banked store passes, a changed value is named."""

from __future__ import annotations

import shutil
from pathlib import Path

REPO = Path(__file__).parents[1]
PAPER = REPO / "evidence" / "paper"


def test_verify_passes_on_the_banked_store_and_names_a_changed_value(tmp_path, cli):
    # every run banked there is finished: its count is the number of run folders, which
    # grows as runs are banked (the maze8 paper runs alone are 40)
    banked = [d for d in (PAPER / "runs").iterdir() if (d / "_manifest.json").is_file()]
    assert len(banked) >= 40
    res = cli("verify", "--results-dir", PAPER)
    assert res.exit_code == 0, res.output
    assert f"verified {len(banked)} finished runs in {PAPER}: every file matches" in res.output
    copy = tmp_path / "paper"
    shutil.copytree(PAPER, copy)
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    target = copy / "runs" / "maze8-base-a81ad359af51-s2" / "episodes.parquet"
    df = pd.read_parquet(target)
    df.loc[5, "return"] += 1.0  # one value in one banked parquet file
    pq.write_table(
        pa.Table.from_pandas(df, schema=pq.read_schema(target), preserve_index=False), target
    )
    res = cli("verify", "--results-dir", copy)
    assert res.exit_code == 1
    assert f"{target}: changed (sha256 differs from the manifest's)" in res.output
    (copy / "runs" / "maze8-base-a81ad359af51-s2" / "_snapshots" / "extra.pt").write_bytes(b"x")
    (copy / "runs" / "maze8-base-a81ad359af51-s3" / "_steps.parquet").unlink()
    res = cli("verify", "--results-dir", copy)
    assert "extra.pt: extra (not in the manifest)" in res.output
    assert "maze8-base-a81ad359af51-s3/_steps.parquet: missing" in res.output
