"""The report's verdict rules (report.CLAIMS), judged on hand-made episode rows written
through the store: for every claim one case that must read "supported", one "not
supported" and one "inconclusive". Then how a verdict is worded."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from practicecli.look import figures
from practicecli.results import store
from practicecli.results.stats import difference_ci
from practicecli.specs.config import to_dict
from practicecli.specs.profiles import resolve
from practicecli.thesis import aggregate, claims, experiments, judging, report
from practicecli.thesis.judging import claim7_verdict, judge

SEEDS = range(5)


# -- hand-made runs ------------------------------------------------------------------------


def write_run(
    results,
    env,
    method,
    seed,
    returns,
    lengths,
    reading="careful",
    extra=0,
    profile="paper",
    device="cpu",
):
    """One finished run (paper profile and cpu unless told) with these episode returns and
    lengths."""
    spec = resolve(env, method, profile, None, reading)
    run = results.run_dir(spec, seed)
    steps = np.cumsum(lengths)
    rows = [
        {
            "env": env,
            "method": method,
            "config_hash": spec.config_hash,
            "seed": seed,
            "episode": i,
            "env_step": int(steps[i]),
            "env_interactions": int(steps[i]) + extra,
            "return": float(r),
            "length": int(lengths[i]),
            "epsilon": 0.1,
            "phase": 0,
            "terminated": True,
            "reading": spec.reading,
            "kind": "train",
        }
        for i, r in enumerate(returns)
    ]
    run.write_rows(rows, [])
    manifest = {
        "run_id": run.name,
        "env": env,
        "method": method,
        "seed": seed,
        "status": "done",
        "profile": profile,
        "reading": spec.reading,
        "config_hash": spec.config_hash,
        "spec": to_dict(spec),
        "device": device,
    }
    run.record(store.Manifest.from_json(manifest))


def maze(results, env, method, switches, reading="careful", profile="paper", devices=None):
    """300 episodes per seed: -100 (100 moves) until the seed's switch, then +10 (10 moves);
    ``devices``: each seed's device (cpu for all unless told)."""
    for seed, switch in zip(SEEDS, switches, strict=True):
        ret = np.where(np.arange(300) < switch, -100.0, 10.0)
        lengths = np.where(ret < 0, 100, 10)
        device = (devices or {}).get(seed, "cpu")
        write_run(results, env, method, seed, ret, lengths, reading, profile=profile, device=device)


def atari(results, env, method, early, late, switch=50, extra=0, spread=0.0):
    """200 games of 10,000 steps (the 2,000,000-step budget): ``early`` until game
    ``switch``, then ``late``; seed k adds ``spread * (k - 2)`` to both."""
    for seed in SEEDS:
        off = spread * (seed - 2)
        ret = np.where(np.arange(200) < switch, early + off, late + off)
        write_run(results, env, method, seed, ret, np.full(200, 10_000), extra=extra)


def verdict_of(results, number, reading="careful"):
    claim = next(c for c in report.CLAIMS if c.number == number)
    r = report.readings.get(reading)
    lines = report._compared_claim(results, claim, None, r).lines()
    last = lines[-1]
    assert last.startswith("- **Verdict: "), lines
    return last.removeprefix("- **Verdict: ").split("** (")[0], lines


# -- the comparison rule itself ------------------------------------------------------------


def test_judge_each_relation_on_hand_intervals():
    assert judge("less", -5, -1) == "supported"
    assert judge("less", 1, 5) == "not supported"
    assert judge("less", -1, 1) == "inconclusive"
    assert judge("less", -1, 0) == "inconclusive"  # touching 0 is not below it
    assert judge("greater", 1, 5) == "supported"
    assert judge("greater", -5, -1) == "not supported"
    assert judge("greater", 0, 5) == "inconclusive"
    assert judge("equal", -2, 2, margin=3) == "supported"
    assert judge("equal", -3, 3, margin=3) == "supported"  # the margin is inclusive
    assert judge("equal", 4, 9, margin=3) == "not supported"
    assert judge("equal", -9, -4, margin=3) == "not supported"
    assert judge("equal", -1, 5, margin=3) == "inconclusive"  # overlap is not equality
    assert judge("equal", -5, 1, margin=3) == "inconclusive"
    assert judge("less", float("nan"), 1) == "inconclusive"


def test_difference_interval_of_medians_with_censored_seeds():
    a = np.array([10.0, 11.0, 12.0, 13.0, 14.0])
    b = np.array([np.inf] * 5)  # never reached
    sa, sb, _, hi = difference_ci(a, b, "median")
    assert sa == 12.0 and sb >= 1e299 and hi < 0  # earlier than never, by any resample
    same = difference_ci(a, a + 0.0, "mean")
    assert same[0] == same[1] == 12.0 and same[2] < 0 < same[3]
    shifted = difference_ci(a + 100, a, "mean")
    # seeds resampled within each sample: sd of the difference sqrt(2 * 2 / 5) = 0.89,
    # so the interval is about 100 ± 1.75
    assert 98.0 < shifted[2] < 100.0 < shifted[3] < 102.0


def test_two_samples_that_mostly_never_reach_differ_by_a_finite_amount():
    """'never' is a number above every time (stats.CENSORED), so two medians of 'never'
    differ by 0, not by inf - inf = NaN: the interval is [<= 0, 0], an honest inconclusive."""
    a = np.array([10.0, np.inf, np.inf, np.inf, np.inf])
    b = np.array([np.inf] * 5)
    _, _, lo, hi = difference_ci(a, b, "median")
    assert np.isfinite(lo) and hi == 0.0 and lo <= 0.0
    assert judge("less", lo, hi) == "inconclusive"


def test_atari_windows_are_fractions_of_the_budget_not_of_how_far_a_run_got(results):
    """A run stopped at half the 2,000,000-step budget: 100 games of 10,000 steps, 0 for
    the first 25 games, then 8. "Early" is the first 25% of the budget (500,000 steps,
    50 games: 25 of 0 and 25 of 8, mean 4), not 25% of the steps it made (25 games of 0)."""
    for seed in SEEDS:
        ret = np.where(np.arange(100) < 25, 0.0, 8.0)
        write_run(results, "breakout", "base", seed, ret, np.full(100, 10_000))
    spec = resolve("breakout", "base", "paper", None, "careful")
    runs = report.analysis.load_method_runs(results, spec)
    assert judging.per_seed(runs, "early").tolist() == [4.0] * 5


def test_the_statistic_is_the_median_for_times_and_the_mean_otherwise(results):
    """Hand-made per-seed numbers: times 10, 11, 12, 13, 100 (median 12, mean 29.2)."""
    maze(results, "maze8", "one-step", [10, 11, 12, 13, 100])
    maze(results, "maze8", "base", [100, 101, 102, 103, 104])
    r = report.readings.get("careful")
    runs = {m: report.analysis.load_method_runs(results, resolve("maze8", m, "paper", None, r))
            for m in ("one-step", "base")}  # fmt: skip
    time = judging.judge_comparison(
        claims.Comparison("maze8", "time", "one-step", "less", "base"), runs["one-step"],
        runs["base"],
    )  # fmt: skip
    # switch at episode k (-100 before, +10 after): one -100 outweighs nine +10s, so the
    # 10-episode mean first reaches 0 when the window holds ten +10s, at episode k + 10
    # (1-based); the median seed switches at 12 (not the mean, 29.2) and at 102
    assert (time.a, time.b) == (12 + 10, 102 + 10)
    final = judging.judge_comparison(
        claims.Comparison("maze8", "final", "one-step", "equal", "base"), runs["one-step"],
        runs["base"],
    )  # fmt: skip
    assert final.a == final.b == 10.0  # every seed ends on +10: the mean, 10


# -- every claim: supported, not supported, inconclusive -----------------------------------


@pytest.mark.parametrize(
    ("one_step", "base", "want"),
    [
        ([30, 31, 32, 33, 34], [100, 101, 102, 103, 104], "supported"),
        ([100, 101, 102, 103, 104], [30, 31, 32, 33, 34], "not supported"),
        ([30, 60, 90, 120, 150], [40, 70, 100, 130, 160], "inconclusive"),
    ],
)
def test_claim1(results, one_step, base, want):
    maze(results, "maze8", "one-step", one_step)
    maze(results, "maze8", "base", base)
    got, lines = verdict_of(results, 1)
    assert got == want
    # careful: the expectation's mean at 0 after 11 episodes, one run's after 11 (11-12)
    assert any(
        "oracle" in ln and "reaches 0 after 11 episodes" in ln
        and "a median of 11 episodes [95% of runs: 11-12]" in ln
        for ln in lines
    )  # fmt: skip


def test_claim1_never_reached_counts_as_later(results):
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34])
    maze(results, "maze8", "base", [300] * 5)  # base never reaches 0
    assert verdict_of(results, 1)[0] == "supported"


def test_claim4(results):
    # supported: maze8 equal within ±30 episodes, maze16 iterative earlier than both
    maze(results, "maze8", "iterative", [50, 51, 52, 53, 54])
    maze(results, "maze8", "one-step", [52, 53, 54, 55, 56])
    maze(results, "maze16", "iterative", [40, 41, 42, 43, 44])
    maze(results, "maze16", "one-step", [150, 151, 152, 153, 154])
    maze(results, "maze16", "base", [200, 201, 202, 203, 204])
    assert verdict_of(results, 4)[0] == "supported"
    # inconclusive: maze8 iterative spread so that the interval straddles the margin
    maze(results, "maze8", "iterative", [20, 50, 80, 110, 140])
    assert verdict_of(results, 4)[0] == "inconclusive"
    # not supported: maze8 iterative 150 episodes later than one-step (outside ±30)
    maze(results, "maze8", "iterative", [200, 201, 202, 203, 204])
    assert verdict_of(results, 4)[0] == "not supported"


def test_claim4_with_a_quick_16x16_panel_is_judged_and_caveated(results, tmp_path):
    # maze8 at the paper profile, maze16 only at quick: each panel takes its own profile,
    # the numbers are judged, and the verdict names the shrunk panel
    maze(results, "maze8", "iterative", [50, 51, 52, 53, 54])
    maze(results, "maze8", "one-step", [52, 53, 54, 55, 56])
    for method, switches in (("iterative", 40), ("one-step", 150), ("base", 200)):
        maze(results, "maze16", method, [switches + k for k in SEEDS], profile="quick")
    claim = next(c for c in report.CLAIMS if c.number == 4)
    out = report._compared_claim(results, claim, None, report.readings.get("careful"))
    assert str(out.verdict) == (
        "inconclusive (shrunk profile `quick` for maze16); the numbers lean: supported"
    )
    assert out.context.startswith("profile paper for maze8, quick for maze16, reading careful")
    # the figure and its aggregate carry each panel's profile
    maze(results, "maze8", "base", [300] * 5)
    fig = experiments.get_figure("fig5.10")
    careful = report.readings.get("careful")
    drawn = figures.draw(fig, results, tmp_path / "f", reading=careful)
    assert drawn.profile == "paper for maze8, quick for maze16"
    agg = aggregate.aggregate_figure(results, fig, None, careful)
    assert agg.groupby("env")["profile"].unique().map(list).to_dict() == {
        "maze8": ["paper"],
        "maze16": ["quick"],
    }
    # asked for one profile, the other panel's runs are missing, with the command to make them
    out = report._compared_claim(results, claim, "paper", report.readings.get("careful"))
    assert out.verdict.runs_missing and out.verdict.category == "inconclusive"
    assert str(out.verdict).startswith("inconclusive (runs missing: maze16/base, maze16/one-step, ")
    # under the reading judged: the command makes that reading's runs, not the default's
    assert "`practice run fig5.10 --seeds 5 --profile paper --reading careful`" in str(out.verdict)
    # a panel missing runs at its own profile: the command names that panel and profile
    for m in results.find_runs(resolve("maze16", "base", "quick", None, "careful")):
        shutil.rmtree(m.dir)
    out = report._compared_claim(results, claim, None, careful)
    assert str(out.verdict) == (
        "inconclusive (runs missing: maze16/base; make them with "
        "`practice run fig5.10 --env maze16 --seeds 5 --profile quick --reading careful`)"
    )
    # a pair of the rule with some seeds but not 5 is named beside the missing ones
    one_step = resolve("maze16", "one-step", "quick", None, "careful")
    for m in [m for m in results.find_runs(one_step) if m.seed in (3, 4)]:
        shutil.rmtree(m.dir)
    out = report._compared_claim(results, claim, None, careful)
    assert str(out.verdict).endswith(
        "--reading careful`; fewer than 5 seeds so far: maze16/one-step (3 of 5))"
    )


def test_a_panel_without_runs_takes_the_profile_of_the_runs_there_are(results):
    """A store of quick Atari runs is told to make its missing games at quick too, not at
    the paper profile no run in it has."""
    from practicecli.thesis import analysis

    for seed in SEEDS:
        write_run(results, "freeway", "base", seed, [0.0] * 5, [2000] * 5, profile="quick")
    # fig5.12: freeway's base runs are at quick, breakout has none: breakout takes quick
    fr = analysis.load_figure_runs(results, experiments.get_figure("fig5.12"), reading="careful")
    assert fr.profiles == {"breakout": "quick", "freeway": "quick"}
    assert analysis.missing_commands(fr) == (
        "`practice run fig5.12 --seeds 5 --profile quick --reading careful`"
    )
    # fig5.7 (breakout alone): the one profile every finished run of the store has
    fig57 = experiments.get_figure("fig5.7")
    assert analysis.load_figure_runs(results, fig57, reading="careful").profiles == {
        "breakout": "quick"
    }
    # asked for a profile, that profile
    assert analysis.load_figure_runs(results, fig57, "paper", reading="careful").profiles == {
        "breakout": "paper"
    }
    # a store with runs at two profiles: no one profile to follow, so paper
    write_run(results, "pong", "base", 0, [0.0] * 5, [2000] * 5, profile="paper")
    assert analysis.load_figure_runs(results, fig57, reading="careful").profiles == {
        "breakout": "paper"
    }


def test_claim4_is_infeasible_under_literal(results):
    for env in ("maze8", "maze16"):
        for method in ("base", "one-step", "iterative"):
            maze(results, env, method, [50, 51, 52, 53, 54], reading="literal")
    got, _ = verdict_of(results, 4, reading="literal")
    assert got.startswith("infeasible under reading literal (the thesis: iterative reaches 0")
    assert "first reaches 0 after 204 episodes" in got
    assert report.feasible(report.readings.get("careful"))
    assert not report.feasible(report.readings.get("literal"))


@pytest.mark.parametrize(
    ("one_step_switch", "base_switch", "want"),
    [(20, 120, "supported"), (120, 20, "not supported"), (60, 60, "inconclusive")],
)
def test_claim2(results, one_step_switch, base_switch, want):
    for env, low, high in (("pong", -20.0, 10.0), ("freeway", 5.0, 30.0)):
        atari(results, env, "one-step", low, high, switch=one_step_switch, spread=1.0)
        atari(results, env, "base", low, high, switch=base_switch, spread=1.0)
    assert verdict_of(results, 2)[0] == want


@pytest.mark.parametrize(
    ("one_step_late", "base_late", "spread", "want"),
    [
        (40.0, 15.0, 1.0, "supported"),
        (15.0, 40.0, 1.0, "not supported"),
        (20.0, 20.5, 4.0, "inconclusive"),
    ],
)
def test_claim3(results, one_step_late, base_late, spread, want):
    atari(results, "breakout", "one-step", 2.0, one_step_late, spread=spread)
    atari(results, "breakout", "base", 2.0, base_late, spread=spread)
    got, lines = verdict_of(results, 3)
    assert got == want
    levels = next(ln for ln in lines if "convergence levels" in ln)
    assert f"one-step {one_step_late:.1f}" in levels and f"base {base_late:.1f}" in levels


def claim5_runs(results, it_breakout, it_freeway_early, it_freeway_late):
    atari(results, "breakout", "iterative", 2.0, it_breakout, spread=1.0)
    atari(results, "breakout", "one-step", 2.0, 20.0, spread=1.0)
    atari(results, "breakout", "base", 2.0, 15.0, spread=1.0)
    atari(
        results, "freeway", "iterative", it_freeway_early, it_freeway_late, switch=100, spread=0.2
    )
    atari(results, "freeway", "one-step", 10.0, 30.0, switch=100, spread=0.2)
    atari(results, "freeway", "base", 5.0, 25.0, switch=100, spread=0.2)


def test_claim5(results):
    # breakout: iterative above both; freeway: an early dip, then the same final return
    # (range of the curves 2..30: margin 2.8)
    claim5_runs(results, 25.0, 4.0, 30.5)
    assert verdict_of(results, 5)[0] == "supported"
    claim5_runs(results, 10.0, 4.0, 30.5)  # breakout iterative below one-step
    assert verdict_of(results, 5)[0] == "not supported"
    claim5_runs(results, 25.0, 4.0, 36.0)  # freeway final 6 above one-step: margin 3.2
    assert verdict_of(results, 5)[0] == "not supported"
    claim5_runs(results, 25.0, 4.0, 32.9)  # 2.9 above, margin 2.89: the interval straddles
    assert verdict_of(results, 5)[0] == "inconclusive"


def claim6_runs(results, shared_early, shared_late, shared_extra):
    for env in ("breakout", "freeway"):
        atari(results, env, "shared", shared_early, shared_late, switch=100, spread=0.2,
              extra=shared_extra)  # fmt: skip
        atari(results, env, "iterative", 10.0, 30.0, switch=100, spread=0.2, extra=100_000)


def test_claim6(results):
    claim6_runs(results, 5.0, 30.0, 0)
    got, lines = verdict_of(results, 6)
    assert got == "supported"
    assert any("interactions" in ln and "**supported**" in ln for ln in lines)
    claim6_runs(results, 5.0, 30.0, 200_000)  # more interactions than iterative
    assert verdict_of(results, 6)[0] == "not supported"
    claim6_runs(results, 10.0, 30.0, 0)  # not slower at first: equal early returns
    assert verdict_of(results, 6)[0] == "inconclusive"


def test_claim7_rule_on_per_seed_shares():
    assert claim7_verdict(np.array([0.9, 0.92, 0.95, 0.91, 0.93]))[0] == "supported"
    assert claim7_verdict(np.array([0.1, 0.2, 0.15, 0.05, 0.12]))[0] == "not supported"
    assert claim7_verdict(np.array([0.5, 0.95, 0.7, 0.99, 0.8]))[0] == "inconclusive"
    assert claim7_verdict(np.array([np.nan]))[0] == "inconclusive"
    assert claim7_verdict(np.array([0.75] * 5))[0] == "supported"  # at the bar counts


def test_the_report_prints_every_rule(results):
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34])
    maze(results, "maze8", "base", [100, 101, 102, 103, 104])
    text = report.build_report(results, reading=report.readings.get("careful"))
    assert text.count("Rule: ") == 7
    assert "Rule: maze8: time of one-step < base." in text
    assert "maze8: time of iterative ≈ one-step (difference within ±10% of the RL budget)" in text
    assert text.count("**Verdict:") == 7
    assert "Claim 1 (fig5.5)\n\n> practice with DQN" in text.replace("## ", "")


# -- wording -------------------------------------------------------------------------------


def test_window_means_are_per_seed(results):
    """Seed k plays early + (k - 2) in every one of its first 50 games (the first 25% of
    the budget): each seed's window mean is its own, not the other seeds'."""
    atari(results, "breakout", "base", early=10.0, late=20.0, spread=1.0)
    spec = resolve("breakout", "base", "paper", None, "careful")
    runs = report.analysis.load_method_runs(results, spec)
    assert judging.per_seed(runs, "early").tolist() == [8.0, 9.0, 10.0, 11.0, 12.0]
    assert judging.per_seed(runs, "convergence").tolist() == [18.0, 19.0, 20.0, 21.0, 22.0]


def test_compare_prints_a_half_episode_median_as_the_report_does(results):
    """Four seeds reach 0 after 20, 30, 41 and 50 episodes (by hand: -100 until the
    switch, +10 after, so the 10-episode mean first reaches 0 ten episodes after it):
    the median is 35.5, printed so in compare's table (not rounded to 36 or 35) and 35.5
    in the report; whole medians stay whole."""
    from typer.testing import CliRunner

    from practicecli.cli import app

    for seed, switch in enumerate([10, 20, 31, 40]):
        ret = np.where(np.arange(300) < switch, -100.0, 10.0)
        write_run(results, "maze8", "base", seed, ret, np.where(ret < 0, 100, 10))
    for seed, switch in enumerate([10, 20, 30]):
        ret = np.where(np.arange(300) < switch, -100.0, 10.0)
        write_run(results, "maze8", "one-step", seed, ret, np.where(ret < 0, 100, 10))
    args = ["compare", "base", "one-step", "--results-dir", str(results.root),
            "--reading", "careful", "--format", "markdown"]  # fmt: skip
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    rows = {line.split("|")[1].strip(): line for line in r.output.splitlines()
            if line.startswith("| base") or line.startswith("| one-step")}  # fmt: skip
    assert "| 35.5 [" in rows["base"] and "(100% reached)" in rows["base"]
    assert "| 30 [20, 40] (100% reached)" in rows["one-step"]
    _, lines = verdict_of(results, 1)
    assert any("one-step median 30.0, base 35.5" in line for line in lines), lines


def test_fig5_7_draws_the_thesis_dotted_convergence_lines(results, tmp_path):
    """Fig. 5.7's two dotted lines are the convergence levels of base and one-step ("the
    lower dotted line represents the convergence level of base DQN model, and the upper
    ... of practice for DQN"): by hand, seeds 18-22 around 20 for base and 28-32 around 30
    for one-step over the last 20 of 200 games, so 20.00 and 30.00. Pong's figure has
    none."""
    atari(results, "breakout", "base", early=10.0, late=20.0, spread=1.0)
    atari(results, "breakout", "one-step", early=10.0, late=30.0, spread=1.0)
    drawn = figures.draw(experiments.get_figure("fig5.7"), results, tmp_path, "paper", {},
                         None, report.readings.get("careful"))  # fmt: skip
    assert drawn.profile == "paper"
    md = next(p for p in drawn.files if p.suffix == ".md").read_text()
    assert (
        "Dotted lines (breakout): the convergence levels, as the thesis draws them (the mean "
        "over seeds of each seed's mean return of the episodes ending in the last 10% of the "
        "budget): base 20.00, one-step 30.00."
    ) in md
    assert experiments.get_figure("fig5.8").convergence_lines == ()
    assert experiments.get_figure("fig5.6").convergence_lines == ()  # the ε figure: none


def test_an_atari_claim_names_the_reading_its_runs_are_labelled_with(results):
    """The named readings change the maze only, so an Atari claim's runs are `literal`
    (as their manifests say) under any --reading; a maze claim names the reading."""
    atari(results, "breakout", "base", early=10.0, late=20.0, spread=1.0)
    atari(results, "breakout", "one-step", early=10.0, late=30.0, spread=1.0)
    _, lines = verdict_of(results, 3, reading="careful")
    assert "(profile paper, reading literal, 5 seeds per run)" in lines[-1], lines[-1]
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34])
    maze(results, "maze8", "base", [100, 101, 102, 103, 104])
    _, lines = verdict_of(results, 1, reading="careful")
    assert "(profile paper, reading careful, 5 seeds per run)" in lines[-1], lines[-1]


def test_the_claim_2_figures_draw_their_thresholds(results, tmp_path):
    """Claim 2 is judged on the time to the threshold (Pong 0, Freeway 20, docs/methods.md):
    fig5.8 and fig5.9 draw it dotted and say so; fig5.7's dotted lines are its convergence
    levels only."""
    for game in ("pong", "freeway", "breakout"):
        for method in ("base", "one-step"):
            atari(results, game, method, early=-5.0, late=5.0)
    said = {}
    for fid in ("fig5.8", "fig5.9", "fig5.7"):
        drawn = figures.draw(experiments.get_figure(fid), results, tmp_path, "paper", {},
                             None, report.readings.get("careful"))  # fmt: skip
        said[fid] = next(p for p in drawn.files if p.suffix == ".md").read_text()
    assert "Dotted black line (pong): the threshold 0 that time to threshold is measured" in (
        said["fig5.8"])  # fmt: skip
    assert "Dotted black line (freeway): the threshold 20 that" in said["fig5.9"]
    assert "Dotted black line" not in said["fig5.7"] and "Dotted lines (breakout)" in said["fig5.7"]
