"""The project's 100k question (practicecli/thesis/atari100k.py): human-normalised scores, the
stratified IQM, the declared rule on three hand-made cases (yes, no, inconclusive) plus
the seed caveat, the sensitivity rule, and the final evaluation of a real Atari run."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from practicecli.results import stats
from practicecli.results.store import Store
from practicecli.run.engine import Engine
from practicecli.specs.methods import build_schedule
from practicecli.specs.profiles import resolve
from practicecli.thesis import analysis, atari100k
from practicecli.thesis.atari100k import hns, question_verdict, sensitivity_verdict


def test_human_normalised_scores_by_hand():
    assert hns("pong", -20.7) == 0.0 and hns("pong", 14.6) == 1.0
    assert hns("breakout", 16.1) == pytest.approx(0.5)  # (16.1 - 1.7) / (30.5 - 1.7)
    assert hns("freeway", 29.6) == 1.0 and hns("freeway", 0.0) == 0.0
    # the margin, in points of each game: 0.02 of the human-random gap
    h, r = atari100k.HUMAN, atari100k.RANDOM
    gaps = {g: atari100k.MARGIN_HNS * (h[g] - r[g]) for g in atari100k.GAMES}
    assert gaps == pytest.approx({"pong": 0.706, "breakout": 0.576, "freeway": 0.592})


def test_stratified_iqm_pools_every_entry_and_resamples_within_tasks():
    # 4 runs x 2 tasks: pooled 8 values 0..7; IQM drops the lowest and highest two: mean(2..5)
    m = np.array([[0.0, 4.0], [1.0, 5.0], [2.0, 6.0], [3.0, 7.0]])
    point, lo, hi = stats.stratified_iqm_ci(m)
    assert point == pytest.approx(3.5)
    assert lo < point < hi
    # every run of a task equal: each resample is the same matrix, a zero-width interval
    same = np.array([[1.0, 9.0]] * 5)
    assert stats.stratified_iqm_ci(same) == pytest.approx((5.0, 5.0, 5.0))
    # within-task resampling never mixes tasks: task values {0} and {10} with 3 runs each
    # keep three of each in every resample, so the interval is the point
    split = np.array([[0.0, 10.0]] * 3)
    assert stats.stratified_iqm_ci(split) == pytest.approx((5.0, 5.0, 5.0))
    # a NaN (a task with fewer runs) is left out of its column
    ragged = np.array([[0.0, 4.0], [np.nan, 4.0]])
    assert stats.stratified_iqm_ci(ragged)[0] == pytest.approx(stats.iqm(np.array([0, 4, 4])))


def _judged(base_points, one_points, game="breakout"):
    a, b = hns(game, np.array(one_points)), hns(game, np.array(base_points))
    _, _, lo, hi = stats.difference_ci(a, b, "mean")
    return question_verdict(lo, hi, len(a), len(b)), lo, hi


def test_question_rule_three_hand_made_cases():
    # yes: the least one-step mean (8) beats the largest base mean (3) by 5 points
    v, lo, _ = _judged([2, 3, 2, 3, 2], [8, 9, 8, 9, 8])
    assert v == "yes" and lo >= 5 / 28.8 - 1e-12
    # no: identical scores, the interval is [0, 0], wholly below the 0.02 margin
    v, lo, hi = _judged([3, 3, 3, 3, 3], [3, 3, 3, 3, 3])
    assert v == "no" and lo == hi == 0.0
    # inconclusive: one seed of five 10 points up; a third of the resamples miss it, so the
    # interval starts at 0 (not above it) and reaches past the margin
    v, lo, hi = _judged([2, 2, 2, 2, 2], [2, 2, 2, 2, 12])
    assert v == "inconclusive" and lo == 0.0 and hi > atari100k.MARGIN_HNS
    # too few seeds: the verdict leans but does not stand
    v, _, _ = _judged([2, 3, 2], [8, 9, 8])
    assert v == "inconclusive (only 3 seeds); the numbers lean: yes"
    assert question_verdict(float("nan"), float("nan"), 5, 5) == "inconclusive"


def test_sensitivity_rule():
    m = atari100k.MARGIN_HNS
    assert sensitivity_verdict(m + 0.01, 0.2) == "sensitive"
    assert sensitivity_verdict(-0.3, -m - 0.001) == "sensitive"
    assert sensitivity_verdict(-m, m) == "not sensitive"
    assert sensitivity_verdict(-0.01, 0.05) == "inconclusive"
    # fewer than the declared 3 seeds: a single seed's interval is a point, so it only leans
    assert sensitivity_verdict(-0.006, -0.006, 1) == (
        "inconclusive (only 1 of 3 seeds); the numbers lean: not sensitive"
    )
    assert sensitivity_verdict(-0.01, 0.05, 2) == "inconclusive (only 2 of 3 seeds)"
    assert sensitivity_verdict(-0.3, -0.1, 3) == "sensitive"


def test_report_withholds_the_sensitivity_verdict_until_its_three_seeds(tmp_path):
    """One banked seed of the arm, 3 points above one-step's score on the same seed:
    (5 + 3 - 1.7) / 28.8 - (5 - 1.7) / 28.8 = 0.104 HNS, outside the margin, so it leans
    "sensitive" and does not stand."""
    from practicecli.thesis import report

    results = Store(tmp_path / "r")
    results.ensure_writable()
    for seed in range(5):
        _write(results, "breakout", "base", seed, [2.0])
        _write(results, "breakout", "one-step", seed, [5.0])
    _write(results, "breakout", "one-step-practice4x", 0, [8.0])
    text = report.build_report(results)
    line = next(ln for ln in text.splitlines() if ln.startswith("Sensitivity arm"))
    assert "4x 0.219, one-step 0.115 over seeds 0; difference 0.104 (one seed, no interval)" in line
    assert line.endswith("→ **inconclusive (only 1 of 3 seeds); the numbers lean: sensitive**")


def test_final_evaluation_of_a_real_atari_run(tmp_path):
    """A smoke Breakout run ends with the final evaluation: 2 whole games at ε = 0.05 (the
    smoke count; 30 at quick and paper), rows of kind eval after the schedule, raw scores,
    the same games on a rerun, and the training rows untouched by it."""
    spec = resolve("breakout", "base", "smoke")
    assert (spec.eval.final_episodes, spec.eval.final_epsilon) == (2, 0.05)
    quick = resolve("breakout", "one-step", "quick").eval
    assert (quick.final_episodes, quick.final_epsilon, quick.final_max_steps) == (30, 0.05, 4_500)
    results = Store(tmp_path / "r")
    results.ensure_writable()
    Engine(spec, 0, results.run_dir(spec, 0), torch.device("cpu")).run()
    df = results.run_dir(spec, 0).episodes()
    ev, train = df[df["kind"] == "eval"], df[df["kind"] == "train"]
    assert len(ev) == 2
    assert (ev["phase"] == len(build_schedule(spec))).all()
    assert (ev["epsilon"] == 0.05).all()
    assert (ev["env_step"] == spec.schedule.rl_budget).all()  # after the last RL step
    assert (ev["length"] <= spec.env.max_episode_steps).all()
    # whole games: Breakout's 5 lives end each evaluation game, not the first lost life
    assert (ev["return"] >= 0).all() and (ev["return"] == ev["return"].round()).all()
    # a second run of the same spec and seed evaluates the same games
    again = Store(tmp_path / "again")
    again.ensure_writable()
    Engine(spec, 0, again.run_dir(spec, 0), torch.device("cpu")).run()
    df2 = again.run_dir(spec, 0).episodes()
    assert df2[["return", "length"]].equals(df[["return", "length"]])
    # the analysis keeps them apart from training rows and from periodic evaluations
    runs = analysis.load_method_runs(results, spec)
    assert runs is not None and len(runs.final_evals) == 2 and len(runs.evals) == 0
    assert analysis.final_eval_scores(runs) == pytest.approx([ev["return"].mean()])
    # and the run without the final evaluation trains identically
    off = resolve("breakout", "base", "smoke", {"eval.final_episodes": "0"})
    plain = Store(tmp_path / "plain")
    plain.ensure_writable()
    Engine(off, 0, plain.run_dir(off, 0), torch.device("cpu")).run()
    ref = plain.run_dir(off, 0).episodes()
    cols = ["episode", "env_step", "return", "length", "epsilon"]
    assert set(ref["kind"]) == {"train"}
    assert train[cols].reset_index(drop=True).equals(ref[cols])


def _write(results, game, arm, seed, evals):
    """One finished quick run of (game, arm): 10 training games of 10,000 steps and a
    final evaluation with these scores (rows as the engine writes them)."""
    from practicecli.results import store
    from practicecli.specs.config import to_dict

    spec = resolve(game, arm, "quick")
    run = results.run_dir(spec, seed)
    n = len(build_schedule(spec))
    row = {"env": game, "method": spec.arm, "config_hash": spec.config_hash, "seed": seed,
           "reading": spec.reading, "terminated": True}  # fmt: skip
    rows = [
        row | {"episode": i, "env_step": 10_000 * (i + 1), "env_interactions": 10_000 * (i + 1),
               "return": 1.0, "length": 10_000, "epsilon": 0.1, "phase": n - 1, "kind": "train"}
        for i in range(10)
    ]  # fmt: skip
    rows += [
        row | {"episode": 10, "env_step": 100_000, "env_interactions": 100_000, "return": r,
               "length": 500, "epsilon": 0.05, "phase": n, "kind": "eval"}
        for r in evals
    ]  # fmt: skip
    run.write_rows(rows, [])
    manifest = {"run_id": run.name, "env": game, "method": spec.arm, "seed": seed,
                "status": "done", "profile": "quick", "reading": spec.reading,
                "config_hash": spec.config_hash, "spec": to_dict(spec)}  # fmt: skip
    run.record(store.Manifest.from_json(manifest))


def test_report_section_judges_the_question_on_a_hand_made_store(tmp_path):
    from practicecli.thesis import report

    results = Store(tmp_path / "r")
    results.ensure_writable()
    for seed in range(5):
        # Breakout: base scores 2 every game, one-step 2 + 3·(seed + 1): means 5..17
        _write(results, "breakout", "base", seed, [2.0, 2.0])
        _write(results, "breakout", "one-step", seed, [2.0 + 3 * (seed + 1)] * 2)
        # Freeway: equal scores, 0 in both
        _write(results, "freeway", "base", seed, [0.0])
        _write(results, "freeway", "one-step", seed, [0.0])
    for seed in range(3):  # the sensitivity arm: exactly one-step's scores
        _write(results, "breakout", "one-step-practice4x", seed, [2.0 + 3 * (seed + 1)] * 2)
    text = report.build_report(results)
    section = text[text.index("## The project's question") :]
    assert "- pong: runs missing (base, one-step)" in section
    # one-step - base on Breakout: at least 3 points, 3 / 28.8 = 0.104 HNS, above 0: yes
    line = next(ln for ln in section.splitlines() if ln.startswith("- breakout"))
    assert line.endswith("→ **yes**"), line
    assert "base 0.010 (5 seeds)" in line  # (2 - 1.7) / 28.8
    line = next(ln for ln in section.splitlines() if ln.startswith("- freeway"))
    assert "difference 95% CI [0.000, 0.000]" in line and line.endswith("→ **no**"), line
    # seeds 0-2 score 5, 8 and 11 in both: mean 8, (8 - 1.7) / 28.8 = 0.219; paired: 0 apart
    assert (
        "4x 0.219, one-step 0.219 over seeds 0, 1, 2; difference 95% CI [0.000, 0.000]" in section
    )
    assert "→ **not sensitive**" in section
    anchors = section[section.index("## Atari 100k") :]
    row = next(ln for ln in anchors.splitlines() if ln.startswith("| breakout"))
    assert "| 1.7 | 30.5 | 1.64 | 1.9 | 19.76 | 19.58 |" in row
    assert "| 11 [" in row and "(n=5; HNS 0.323)" in row  # one-step mean 11: (11-1.7)/28.8
    assert "- iterative: no runs" in anchors
    assert "Mnih et al. 2015" in anchors and "normalization_utils.py" in anchors


def test_report_section_counts_a_single_seed_in_the_singular(tmp_path):
    from practicecli.thesis import report

    results = Store(tmp_path / "r")
    results.ensure_writable()
    _write(results, "freeway", "one-step", 0, [0.0])
    for seed in range(2):
        _write(results, "freeway", "base", seed, [29.6])  # HNS 1 a game
    text = report.build_report(results)
    line = next(ln for ln in text.splitlines() if ln.startswith("- freeway: one-step mean"))
    assert "one-step mean HNS 0.000 (1 seed), base 1.000 (2 seeds)" in line, line
    assert line.endswith("→ **inconclusive (only 1 seed); the numbers lean: no**"), line
    # the anchors table gives one seed no interval, two seeds one
    anchors = text[text.index("## Atari 100k") :]
    row = next(ln for ln in anchors.splitlines() if ln.startswith("| freeway"))
    assert "| 0 (one seed, no interval; HNS 0.000) |" in row, row
    assert "| 29.6 [29.6, 29.6] (n=2; HNS 1.000) |" in row, row
    iqm = [ln for ln in anchors.splitlines() if ln.startswith(("- base (", "- one-step ("))]
    assert iqm == [
        "- base (freeway): IQM HNS 1.000 [95% CI 1.000, 1.000]",
        "- one-step (freeway): IQM HNS 0.000 (one seed per game, no interval)",
    ], iqm


def test_the_sensitivity_arm_on_one_seed_prints_no_interval(tmp_path):
    from practicecli.thesis import report

    results = Store(tmp_path / "r")
    results.ensure_writable()
    _write(results, "breakout", "one-step", 0, [4.58])  # (4.58 - 1.7) / 28.8 = 0.100
    _write(results, "breakout", "one-step-practice4x", 0, [7.46])  # 0.200
    text = report.build_report(results)
    line = next(ln for ln in text.splitlines() if ln.startswith("Sensitivity arm"))
    assert line.endswith(
        "4x 0.200, one-step 0.100 over seeds 0; difference 0.100 (one seed, no interval) "
        "→ **inconclusive (only 1 of 3 seeds); the numbers lean: sensitive**"
    ), line


def test_the_docs_anchors_table_is_the_modules():
    """docs/atari100k.md's anchors table says exactly what the report uses."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "atari100k.md").read_text()
    rows = {ln.split("|")[1].strip(): ln for ln in text.splitlines() if ln.startswith("| ")}
    for game in atari100k.GAMES:
        cells = [c.strip() for c in rows[game].split("|")[2:-1]]
        want = [atari100k.RANDOM[game], atari100k.HUMAN[game], atari100k.DOPAMINE_DQN_250K[game]]
        want += [atari100k.PUBLISHED[m][game][0] for m in atari100k.PUBLISHED]
        assert [float(c) for c in cells] == want, game


def test_compare_labels_atari_runs_by_the_reading_they_ran_under(tmp_path):
    """The named readings change the maze only: on Atari two --reading give one group
    (not the same runs twice), and a missing method's row says `literal`, as its runs
    will, not the default maze reading."""
    import json
    import shutil
    from pathlib import Path

    from typer.testing import CliRunner

    from practicecli.cli import app

    banked = Path(__file__).parent.parent / "evidence" / "atari100k" / "runs"
    r = tmp_path / "r"
    for d in sorted(banked.glob("pong-base-*")):  # the 5 banked Pong base runs
        shutil.copytree(d, r / "runs" / d.name)
    res = CliRunner().invoke(app, ["compare", "base", "one-step", "--env", "pong",
                                   "--results-dir", str(r), "--reading", "eps-per-step",
                                   "--reading", "literal", "--format", "json"])  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output)
    assert [(x["method"], x["reading"], x["seeds"]) for x in rows] == [
        ("base", "literal", 5),
        ("one-step", "literal", 0),
    ]
    assert rows[1]["missing"] is True and "--method one-step" in rows[1]["command"]


def test_the_readme_and_results_page_say_what_the_banked_store_holds():
    """The README's Atari block and docs/results.md's run table and figures are what
    `benchmarks/atari_results.py` writes from `evidence/atari100k` as it is: a banking
    that forgot to rerun it fails here. Every figure shown is drawn from all of its runs
    (its sidecar names 5 seeds of each arm), and no figure shown lacks a run."""
    import importlib.util
    import re
    from pathlib import Path

    root = Path(__file__).parents[1]
    spec = importlib.util.spec_from_file_location("atari_results", root / "benchmarks" /
                                                  "atari_results.py")  # fmt: skip
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    results = Store(root / "evidence" / "atari100k")
    have = mod.banked(results)
    done = [f for f in mod.GALLERY if (mod.DRAWN / f"{f}.png").exists()
            and mod.figure_runs(have, f)[0] == mod.figure_runs(have, f)[1]]  # fmt: skip

    def block(path: Path, tag: str) -> str:
        text = path.read_text()
        return re.search(f"<!-- {tag}: begin -->\n(.*?)\n<!-- {tag}: end -->", text, re.S)[1]

    with np.errstate(all="ignore"):
        readme = mod.readme_block(results, done).strip()
    assert block(root / "README.md", "atari gallery") == readme
    page = root / "docs" / "results.md"
    assert block(page, "atari runs") == mod.runs_block(results).strip()
    assert block(page, "atari figures") == mod.figures_block(have, done).strip()
    n, total, _ = mod.counts(results)  # the README's link lands on the section's heading
    assert f"\n{mod.heading(n == total)}\n" in page.read_text()
    assert f"docs/results.md#{mod.anchor(n == total)})" in readme
    from practicecli.thesis import experiments

    for fig in done:
        sidecar = (mod.DRAWN / f"{fig}.md").read_text()
        seeds = next(ln for ln in sidecar.splitlines() if ln.startswith("| seeds |"))
        # fig6.2 is drawn from the one-step runs (base's are its reference)
        keys = experiments.FIGURES[fig].run_keys()
        keys = [("breakout", "one-step")] if fig == "fig6.2" else keys
        assert all(f"{g}/{m} 5" in seeds for g, m in keys), (fig, seeds)
