"""`practice bench`: the JSON figures exist and agree with what was measured (no timing
assertions: speed is checked by reading the benchmarks, never by tests)."""

from __future__ import annotations

import json


def test_bench_replay_json_counts_real_breakout_transitions(cli):
    r = cli("bench", "replay", "--env", "breakout", "--capacity", "600", "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.output.strip().splitlines()[-1])
    assert row["transitions"] == 600 and row["capacity"] == 600
    assert row["bytes_per_slot_allocated"] == 84 * 84 + 6
    assert row["fill_transitions_per_s"] > 0 and row["sample_batches_per_s"] > 0
    assert row["games"] >= 1  # a random Breakout game lasts about 150 steps


def test_bench_practice_slice_equals_full_head(cli):
    r = cli("bench", "practice", "--env", "maze8", "--steps", "1", "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.output.strip().splitlines()[-1])
    assert row["head_parameters"] == 4 * 80 * 80 * 3 * 513  # Linear(512, |A|·19200) + bias
    assert row["max_loss_diff"] < 1e-6 and row["max_grad_diff"] < 1e-5
    assert row["taken_updates_per_s"] > 0 and row["full_updates_per_s"] > 0


def test_bench_bad_env_is_a_usage_error(cli):
    r = cli("bench", "replay", "--env", "atlantis")
    assert r.exit_code == 2
    assert "atlantis" in r.output and "breakout" in r.output
