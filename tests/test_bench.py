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
    r = cli("bench", "practice", "--env", "maze8", "--steps", "1", "--rounds", "1", "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.output.strip().splitlines()[-1])
    assert row["head_parameters"] == 4 * 80 * 80 * 3 * 513  # Linear(512, |A|·19200) + bias
    assert row["max_loss_diff"] < 1e-6 and row["max_grad_diff"] < 1e-5
    assert row["taken_updates_per_s"] > 0 and row["full_updates_per_s"] > 0
    assert row["plain_updates_per_s"] > 0  # full head, PyTorch's default Adam
    ratio = row["taken_updates_per_s"] / row["plain_updates_per_s"]
    assert row["taken_vs_plain"] == round(ratio, 2)
    assert {"cpu", "cores", "threads", "torch", "date"} <= set(row["machine"])  # its machine


def test_bench_bad_env_is_a_usage_error(cli):
    r = cli("bench", "replay", "--env", "atlantis")
    assert r.exit_code == 2
    assert "atlantis" in r.output and "breakout" in r.output


def test_bench_update_engine_and_bare_loop_on_the_paper_maze_update(cli):
    r = cli("bench", "update", "--env", "maze8", "--updates", "2", "--rounds", "1", "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.output.strip().splitlines()[-1])
    assert row["batch_size"] == 50 and row["separate_target_network"] is False  # Table 5.1
    for k in ("engine_updates_per_s", "bare_updates_per_s", "bare_nchw_updates_per_s"):
        assert row[k] > 0
    ratio = row["engine_updates_per_s"] / row["bare_updates_per_s"]
    assert row["engine_vs_bare"] == round(ratio, 3)
    assert row["engine_compiled"] is False  # auto: a 300-episode maze run is not compiled
    assert "engine_eager_updates_per_s" not in row


def test_bench_update_compiled_engine_is_timed_beside_its_eager_update(cli):
    args = ("--env", "maze8", "--compile", "on", "--updates", "2", "--rounds", "1", "--json")
    r = cli("bench", "update", *args)
    assert r.exit_code == 0, r.output
    row = json.loads(r.output.strip().splitlines()[-1])
    assert row["engine_compiled"] is True
    ratio = row["engine_updates_per_s"] / row["engine_eager_updates_per_s"]
    assert row["compiled_vs_eager"] == round(ratio, 3)


def test_bench_throughput_maze_counts_steps_after_learning_starts(cli):
    r = cli("bench", "throughput", "--env", "maze8", "--steps", "120", "--json")
    assert r.exit_code == 0, r.output
    row = json.loads(r.output.strip().splitlines()[-1])
    assert row["env_steps"] == 120 and row["learning_starts"] == 50 and row["train_every"] == 1
    assert row["sps_after_learning_starts"] > 0
    # the replay holds 50 complete transitions after the 51st step (the newest one is
    # complete when the next step comes, or the episode ends): the first update is there
    assert row["first_update_at_step"] == 51
    assert row["compiled"] is False and row["first_update_s"] > 0


def test_bench_bad_compile_mode_is_a_usage_error(cli):
    r = cli("bench", "throughput", "--env", "maze8", "--compile", "yes")
    assert r.exit_code == 2
    assert "--compile yes" in r.output and "auto, on, off" in r.output


def test_bench_steps_below_learning_starts_is_a_usage_error(cli):
    r = cli("bench", "throughput", "--env", "breakout", "--steps", "5000")
    assert r.exit_code == 2
    assert "5000" in r.output and "learning_starts=10000" in r.output


def test_bench_zero_rounds_is_a_usage_error(cli):
    r = cli("bench", "update", "--env", "maze8", "--rounds", "0")
    assert r.exit_code == 2
    assert "--rounds 0" in r.output and ">= 1" in r.output
