"""A figure id drawn into files: faint per-seed lines under each method, and a figure that
says where it came from and is not replaced from another store."""

from __future__ import annotations

from typer.testing import CliRunner

from practicecli.cli import app

runner = CliRunner()


def invoke(*args, env=None):
    return runner.invoke(app, [str(a) for a in args], env=env)


def test_seed_lines_are_drawn_faintly_under_each_method():
    import matplotlib.pyplot as plt
    import numpy as np

    from practicecli.look import plots

    x = np.arange(3.0)
    seeds = np.array([[0.0, 1, 2], [2, 2, 2]])
    curve = (seeds.mean(0), seeds.min(0), seeds.max(0))
    fig, ax = plt.subplots()
    plots.plot_curves(ax, x, {"base": curve}, xlabel="", ylabel="", seed_lines={"base": seeds})
    faint = [ln for ln in ax.lines if ln.get_alpha() is not None and ln.get_alpha() < 0.5]
    assert [list(ln.get_ydata()) for ln in faint] == [[0, 1, 2], [2, 2, 2]]
    (agg,) = [ln for ln in ax.lines if ln.get_label().startswith("Base DQN")]
    assert agg.get_zorder() > faint[0].get_zorder()  # the aggregate on top
    plt.close(fig)


def test_a_figure_says_where_it_came_from_and_is_not_replaced_from_elsewhere(
    tmp_path, copy_smoke_runs
):
    """Item 7: store, profile, reading and commit in the PNG's and PDF's metadata and in
    the sidecar .md; a draw from another store into the same name is refused (exit 2, one
    line, nothing changed) unless --replace; another look gets its own name (item 9)."""
    import hashlib

    from PIL import Image

    from practicecli.results import provenance

    for name in ("A", "B"):
        copy_smoke_runs(tmp_path / name, ("base", "one-step"), (0, 1))
    figs = tmp_path / "F"
    r = invoke("plot", "fig5.5", "--results-dir", tmp_path / "A", "--figures-dir", figs)
    assert r.exit_code == 0, r.output
    commit = (provenance.git_commit() or "")[:12]
    side = (figs / "fig5.5.md").read_text()
    for row in (f"| store | {tmp_path / 'A'} |", "| profile | smoke |",
                "| reading | eps-per-step |", "| seeds | maze8/base 2, maze8/one-step 2 |",
                "| aggregate | mean over seeds with its 95% bootstrap band |"):  # fmt: skip
        assert row in side, side
    assert commit and f"| commit | {commit} |" in side
    text = Image.open(figs / "fig5.5.png").text
    assert (
        f"store {tmp_path / 'A'}; profile smoke; reading eps-per-step; commit {commit}"
        in (text["Description"])
    )
    assert b"profile smoke" in (figs / "fig5.5.pdf").read_bytes()

    def prints():
        return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in figs.iterdir()}

    before = prints()
    r = invoke("plot", "fig5.5", "--results-dir", tmp_path / "B", "--figures-dir", figs)
    assert r.exit_code == 2
    assert r.output.strip() == (
        f"error: {figs / 'fig5.5.png'}: drawn from {tmp_path / 'A'} (profile smoke); this one "
        f"is from {tmp_path / 'B'} (profile smoke): pass --replace to replace it, or choose "
        "another --figures-dir"
    )
    assert prints() == before
    r = invoke("plot", "fig5.5", "--results-dir", tmp_path / "B", "--figures-dir", figs,
               "--seed-lines", "--estimator", "iqm")  # fmt: skip
    assert r.exit_code == 0, r.output  # another look, another name: nothing replaced
    assert (figs / "fig5.5-iqm-seeds.png").exists() and prints().items() >= before.items()
    assert "interquartile mean over seeds with its 95% bootstrap band; a faint line per seed" \
        in (figs / "fig5.5-iqm-seeds.md").read_text()  # fmt: skip
    r = invoke("plot", "fig5.5", "--results-dir", tmp_path / "B", "--figures-dir", figs,
               "--replace")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert f"| store | {tmp_path / 'B'} |" in (figs / "fig5.5.md").read_text()
    bad = invoke("plot", "fig5.5", "--estimator", "mode", "--results-dir", tmp_path / "B")
    assert bad.exit_code == 2
    assert "--estimator mode: unknown (valid: mean, median, iqm)" in bad.output


def test_an_atari_curve_is_drawn_where_every_seed_has_a_value(tmp_path):
    import numpy as np

    from practicecli.look import figures, origin
    from practicecli.results.store import Store
    from practicecli.specs.profiles import resolve
    from practicecli.thesis import analysis, experiments
    from tests.test_report import write_run

    results = Store(tmp_path / "r")
    # seed 0: 100 games of 1,000 steps (to 100,000); seed 1: 98 of them (to 98,000),
    # every game scoring -20 for seed 0 and -18 for seed 1
    for method in ("base", "one-step"):
        for seed, games, score in ((0, 100, -20.0), (1, 98, -18.0)):
            write_run(
                results, "pong", method, seed, np.full(games, score), np.full(games, 1000),
                reading="literal", profile="quick",
            )  # fmt: skip
    fig = experiments.get_figure("fig5.8")
    fr = analysis.load_figure_runs(results, fig, "quick")
    grid, curves, n_seeds, matrices = figures._panel_curves(
        fr, fig.panels[0], lambda runs: analysis.seed_curves(runs)[:2]
    )
    mean, low, high = curves["base"]
    both = (grid >= 1000) & (grid <= 98_000)  # both seeds have a game behind them
    assert np.allclose(mean[both], -19.0) and np.isnan(mean[~both]).all()
    assert np.isnan(low[~both]).all() and np.isnan(high[~both]).all()
    # the seeds' own lines are kept whole: seed 0 goes on alone to 100,000
    assert np.isfinite(matrices["base"][0][grid > 98_000]).all()
    assert n_seeds == {"base": 2, "one-step": 2}
    spec = resolve("pong", "base", "quick")
    assert origin.setting_words(spec) == "100k agent steps"  # in the panel's title
    assert origin.setting_words(resolve("pong", "base", "paper")) == "2M agent steps"
    # the named readings change the maze only: an Atari figure's runs are `literal`,
    # whatever reading is asked for (the default, here), as their manifests say
    drawn = figures.draw(fig, results, tmp_path / "figs", "quick", {}, None)
    assert drawn.profile == "quick"
    assert "| reading | literal |" in (tmp_path / "figs" / "fig5.8.md").read_text()
    assert origin.setting_words(resolve("maze8", "base", "paper")) == "reading eps-per-step"
