"""Export and import of finished runs between stores: a round trip, and a conflicting run
refused."""

from __future__ import annotations

import pandas as pd
import pytest
import torch

from practicecli.errors import RunFailure
from practicecli.results import bank
from practicecli.results.store import Store

CPU = torch.device("cpu")


@pytest.mark.slow
def test_export_import_round_trip_and_a_conflicting_run_is_refused(tmp_path, cli):
    src = tmp_path / "src"
    res = cli("run", "fig5.5", "--profile", "smoke", "--results-dir", src, "--device", "cpu")
    assert res.exit_code == 0, res.output
    bankdir, work = tmp_path / "bank", tmp_path / "work"
    res = cli("export", "--results-dir", src, "--to", bankdir)
    assert res.exit_code == 0 and "2 runs copied" in res.output
    # no checkpoints, conv layers only in the snapshots
    files = {p.name for p in bankdir.rglob("*") if p.is_file()}
    assert not any("checkpoint" in f for f in files)
    one = next(bankdir.glob("runs/*one-step*/_snapshots/final.pt"))
    snap = torch.load(one, weights_only=True)  # plain: nothing to unpickle
    assert sorted(snap["q"]) == sorted(
        f"conv{i}.{t}" for i in (1, 2, 3) for t in ("weight", "bias")
    )
    assert cli("import", bankdir, "--results-dir", work).exit_code == 0
    a, b = pd.read_parquet(src / "runs"), pd.read_parquet(work / "runs")
    key = ["method", "episode"]
    assert (
        a.sort_values(key).reset_index(drop=True).equals(b.sort_values(key).reset_index(drop=True))
    )
    again = cli("import", bankdir, "--results-dir", work)
    assert again.exit_code == 0 and "0 runs copied, 2 already there" in again.output
    # a run with the same identity and different rows: refused, naming both, nothing written
    run = next((bankdir / "runs").glob("*base*"))
    df = pd.read_parquet(run / "episodes.parquet")
    df.loc[0, "return"] += 1.0
    df.to_parquet(run / "episodes.parquet", index=False)
    # as another machine's run would be: its manifest's file hashes are its own (a file
    # changed behind its manifest's back is refused as changed: tests/test_security.py)
    from practicecli.results import integrity
    from practicecli.results.store import RunDir

    other = RunDir(run)
    manifest = other.manifest()
    assert manifest is not None
    manifest.files = integrity.file_hashes(other)
    other.record(manifest)
    before = {p: p.read_bytes() for p in (work / "runs").rglob("*") if p.is_file()}
    res = cli("import", bankdir, "--results-dir", work)
    assert res.exit_code == 1
    assert str(run) in res.output and str(work / "runs" / run.name) in res.output
    assert {p: p.read_bytes() for p in (work / "runs").rglob("*") if p.is_file()} == before
    with pytest.raises(RunFailure, match="different rows"):
        bank.copy_runs([Store(bankdir)], Store(work))
    bad = cli("import", tmp_path / "nothing", "--results-dir", work)
    assert bad.exit_code == 2 and "not a results store" in bad.output


def test_export_figures_banks_snapshots_only_of_the_runs_an_activation_figure_draws(
    tmp_path, cli, copy_smoke_runs
):
    src = tmp_path / "src"
    copy_smoke_runs(src, ("base", "one-step", "iterative"))
    bankdir = tmp_path / "bank"
    res = cli("export", "--results-dir", src, "--to", bankdir, "--snapshots", "figures")
    assert res.exit_code == 0 and "3 runs copied" in res.output, res.output
    kept = {}
    for m in Store(bankdir).manifests():
        assert m.dir is not None
        kept[m.method] = sorted(p.name for p in m.dir.glob("_snapshots/*.pt"))
        source = sorted(p.name for p in (src / "runs" / m.dir.name).glob("_snapshots/*.pt"))
        assert source  # every smoke run keeps snapshots in its own store
        if m.method != "iterative":  # fig6.1 draws maze8 one-step and base: theirs stay
            assert kept[m.method] == source
    assert kept["iterative"] == []  # no activation figure draws iterative: none banked
    final = next(bankdir.glob("runs/*one-step*/_snapshots/final.pt"))
    assert sorted(torch.load(final, weights_only=True)["q"]) == sorted(
        f"conv{i}.{t}" for i in (1, 2, 3) for t in ("weight", "bias")
    )
    assert cli("verify", "--results-dir", bankdir).exit_code == 0
    figs = tmp_path / "figs"
    r = cli("plot", "fig6.1", "--results-dir", bankdir, "--figures-dir", figs)
    assert r.exit_code == 0 and (figs / "fig6.1.png").stat().st_size > 5_000, r.output
    bad = cli("export", "--results-dir", src, "--to", tmp_path / "b2", "--snapshots", "some")
    assert bad.exit_code == 2
    assert "--snapshots some: unknown (valid: conv, figures, all, none)" in bad.output
    assert not (tmp_path / "b2").exists()
