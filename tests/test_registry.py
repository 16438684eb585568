"""The one environment registry: its answers, and its agreement check against every
other table of environment facts (config.ENVS, envs.atari.GAMES, data/rates.json),
which runs at import."""

from __future__ import annotations

import copy
import dataclasses
import json
import re
from importlib import resources

import pytest

from practicecli.envs import atari, registry
from practicecli.errors import UsageError
from practicecli.specs import config

RATES = json.loads(resources.files("practicecli.data").joinpath("rates.json").read_text())


def test_the_real_tables_agree():
    registry.check_tables()  # also ran at import; here its answer is seen


@pytest.mark.parametrize(
    ("plant", "named"),
    [
        ("drop_registry", "freeway: in config.ENVS but not in envs.registry.ENVS"),
        ("extra_registry", "asterix: in envs.registry.ENVS but not in config.ENVS"),
        ("drop_game", "freeway: a game with no entry in envs.atari.GAMES"),
        ("drop_rate", "pong: no seconds_per_practice_step in data/rates.json"),
        ("extra_game", "asterix: in envs.atari.GAMES but not in envs.registry.ENVS"),
    ],
)
def test_a_missing_piece_fails_and_names_it(plant, named):
    reg = dict(registry.ENVS)
    ids = config.ENVS
    games = dict(atari.GAMES)
    rates = copy.deepcopy(RATES)
    if plant == "drop_registry":
        del reg["freeway"]
    elif plant == "extra_registry":
        reg["asterix"] = dataclasses.replace(reg["pong"], id="asterix")
    elif plant == "drop_game":
        del games["freeway"]
    elif plant == "drop_rate":
        del rates["seconds_per_practice_step"]["pong"]
    else:
        games["asterix"] = "Asterix"
    with pytest.raises(registry.RegistryMismatch, match=re.escape(named)):
        registry.check_tables(reg, ids, games, rates)


def test_the_registry_answers_what_a_module_asks_of_an_environment():
    assert registry.grids() == ("maze8", "maze16")
    assert registry.games() == ("pong", "breakout", "freeway")
    assert registry.is_grid("maze16") and not registry.is_grid("pong")
    assert registry.info("maze16").pixels == (160, 160)  # 16 cells of 10 pixels
    assert registry.info("breakout").x_unit == "env steps"
    with pytest.raises(UsageError, match=r"unknown environment 'maze9' \(valid: maze8, maze16, "):
        registry.is_grid("maze9")
