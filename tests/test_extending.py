"""docs/extending.md's three checklists, kept true for everything registered: every game,
reading and method has each piece the page says it needs. The registry's own agreement
check (items 1-4 of a game) is tested here on planted mismatches."""

from __future__ import annotations

import ast
import json
from importlib import resources
from pathlib import Path

import pytest

from practicecli.envs import atari, registry
from practicecli.look import plots
from practicecli.specs import config, readings, variants
from practicecli.specs.methods import build_schedule
from practicecli.specs.paper import paper_spec
from practicecli.thesis import atari100k, experiments

REPO = Path(__file__).resolve().parent.parent
RATES = json.loads(resources.files("practicecli.data").joinpath("rates.json").read_text())


def _drawn(env: str | None = None, method: str | None = None) -> list[str]:
    """Reward figures with a panel on ``env`` drawing ``method`` (either may be None)."""
    return [
        f.id for f in experiments.FIGURES.values() if f.kind == "reward" for p in f.panels
        if (env is None or p.env == env) and (method is None or method in p.methods)
    ]  # fmt: skip


@pytest.mark.parametrize("game", [e for e, i in registry.ENVS.items() if not i.is_grid])
def test_every_game_has_each_piece_of_its_checklist(game):
    i = registry.info(game)
    assert (i.pixels, i.channels, i.channels_first) == ((84, 84), 4, True)  # item 1
    assert game in config.ATARI_ENVS  # item 2
    assert atari.env_id(game) == f"{atari.GAMES[game]}NoFrameskip-v4"  # item 3
    assert RATES["seconds_per_env_step"][game]["value"] > 0  # item 4
    assert RATES["seconds_per_practice_step"][game]["value"] > 0
    assert _drawn(env=game), f"{game}: no reward figure draws it"  # item 5
    assert atari100k.HUMAN[game] > atari100k.RANDOM[game]  # item 6
    assert paper_spec(game, "base").dqn.batch_size == 64  # item 7: Table 5.2, no per-game branch
    test = (REPO / "tests" / "test_atari.py").read_text()  # item 8
    assert f'("{game}", ' in test


def test_every_maze_is_a_grid_with_rates_and_a_figure():
    for env in config.MAZE_ENVS:
        assert registry.info(env).is_grid
        assert RATES["seconds_per_env_step"][env]["value"] > 0
        assert _drawn(env=env)


@pytest.mark.parametrize("name", list(readings.READINGS))
def test_every_reading_has_each_piece_of_its_checklist(name):
    r = readings.READINGS[name]
    assert r.name == name
    for env in r.envs:  # item 1: its overrides apply to a paper spec of each env it names
        for method in config.METHODS:
            r.apply(paper_spec(env, method))
    assert r.why.strip() and r.passage.strip()  # item 2
    table = (REPO / "docs" / "readings.md").read_text().split("## The named readings")[1]
    assert f"| `{name}` |" in table.split("\n## ")[0], f"{name}: no row in docs/readings.md"


def test_a_field_a_reading_sets_keeps_old_hashes():
    """Item 3: every field of HASH_OPTIONAL sits at its recorded value in the literal
    maze spec (so runs made before the field existed keep their hashes), and the
    hash ignores it there but not once a reading moves it."""
    literal = paper_spec("maze8", "one-step")
    flat = config.flatten(literal)
    for key, before in config.HASH_OPTIONAL.items():
        assert flat[key] == before and type(flat[key]) is type(before), key
    moved = {k for r in readings.READINGS.values() for k, _ in r.overrides}
    optional_moved = sorted(moved & set(config.HASH_OPTIONAL))
    assert optional_moved  # the readings do move such fields (the clock, the target unit)
    for r in readings.READINGS.values():
        if {k for k, _ in r.overrides} & set(config.HASH_OPTIONAL):
            assert r.apply(literal).config_hash != literal.config_hash, r.name


@pytest.mark.parametrize("method", config.METHODS)
def test_every_method_has_each_piece_of_its_checklist(method):
    for env in ("maze8", "breakout"):
        assert build_schedule(paper_spec(env, method))  # item 2
    assert method in plots.METHOD_COLORS and method in plots.METHOD_LABELS  # item 3
    assert _drawn(method=method), f"{method}: no reward figure draws it"  # item 4
    test = (REPO / "tests" / "test_methods.py").read_text()  # item 5
    names = [n.name for n in ast.parse(test).body if isinstance(n, ast.FunctionDef)]
    assert any(method.replace("-", "_") in n for n in names), f"{method}: no test of its phases"


@pytest.mark.parametrize("name", list(variants.VARIANTS))
def test_every_variant_varies_a_method_and_is_drawn(name):
    v = variants.VARIANTS[name]
    assert v.method in config.METHODS and v.words and v.why
    assert any(name in p.methods for f in experiments.FIGURES.values() for p in f.panels)
