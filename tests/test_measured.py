"""A run's cost per unit from its own clock: an unfinished run's so far, and the
estimates that rest on it where no finished run of this CPU gives a rate (a maze16
paper run takes longer than a session, so its seeds still to come are planned from the
first one's progress)."""

from __future__ import annotations

import json
import os

from practicecli.results import store
from practicecli.results.provenance import cpu_id, cpu_info, describe_cpu
from practicecli.run import costs
from practicecli.run.measured import MIN_PROGRESS_S, progress_rates
from tests.test_first_hour import _manifest


def _unfinished(tmp_path, status="interrupted", **counters):
    m, _ = _manifest(tmp_path, method="iterative", env="maze16", profile="paper", **counters)
    m.status = status
    return m


def test_an_unfinished_runs_rates_by_hand(tmp_path):
    # maze16 iterative at paper, stopped at practice update 1,326 of its first 10,000
    m = _unfinished(tmp_path, practice_updates=1326, env_step=40, phase_wall_s={
        "collect": 9.9, "practice": 1092.2, "train": 12.0})  # fmt: skip
    got = progress_rates(m)
    assert got["seconds_per_practice_step"] == round(1092.2 / 1326, 6)  # 0.823680
    assert "seconds_per_env_step" not in got  # 12 s of RL: under MIN_PROGRESS_S
    assert "seconds_per_collect_step" not in got  # collection: whole runs only
    assert got["torch_threads"] == 1 and got["cpus"] == ["Test CPU (AVX2)"]
    later = _unfinished(tmp_path, status="running", practice_updates=24_000, env_step=3_000,
                        phase_wall_s={"practice": 19_800.0, "train": 600.0})  # fmt: skip
    assert progress_rates(later)["seconds_per_env_step"] == 0.2  # 600 s / 3,000 steps
    assert progress_rates(later)["seconds_per_practice_step"] == 0.825
    for status in ("done", "failed"):  # whole runs, or none
        assert progress_rates(_unfinished(tmp_path, status=status, practice_updates=1326,
                                          phase_wall_s={"practice": 1092.2})) == {}  # fmt: skip
    assert MIN_PROGRESS_S == 300.0


def _bank(results, manifests):
    for i, m in enumerate(manifests):
        m.run_id, m.seed = f"run{i}", i
        d = results.runs / m.run_id
        d.mkdir(parents=True)
        (d / "_manifest.json").write_text(json.dumps(m.to_json()))


def test_unfinished_runs_of_this_family_and_model_fill_in_only_what_no_finished_run_gives(
    tmp_path,
):
    results = store.Store(tmp_path / "r")
    results.ensure_writable()
    here = {"cpu": "Test CPU (AVX2)", "cpu_id": "family 26 model 2"}
    done, _ = _manifest(tmp_path, env="maze16", env_step=400, phase_wall_s={"train": 80.0})
    done.sessions = [here]
    mine = _unfinished(tmp_path, practice_updates=1000, env_step=1000,
                       phase_wall_s={"practice": 800.0, "train": 400.0})  # fmt: skip
    mine.sessions = [here, here]  # two sessions, both here
    elsewhere = _unfinished(tmp_path, practice_updates=1000, phase_wall_s={"practice": 3000.0})
    elsewhere.sessions = [{"cpu": "Test CPU (AVX2)", "cpu_id": "family 25 model 1"}]
    unrecorded = _unfinished(tmp_path, practice_updates=1000, phase_wall_s={"practice": 5000.0})
    unrecorded.sessions = [{"cpu": "Test CPU (AVX2)"}]  # no family and model: not counted
    _bank(results, [done, mine, elsewhere, unrecorded])
    eff = costs.worker_efficiency() if len(os.sched_getaffinity(0)) > 1 else 1.0
    got = costs.store_rates(results, "Test CPU (AVX2)", "family 26 model 2", unfinished=True)
    step = got["seconds_per_env_step"]["maze16"]  # the finished run's 0.2, not 0.4
    assert step["value"] == round(80.0 / 400 * eff, 6)
    assert step["source"] == f"median of 1 finished run of this family and model in {results.root}"
    practice = got["seconds_per_practice_step"]["maze16"]  # only the unfinished run has it
    assert practice["value"] == round(800.0 / 1000 * eff, 6)
    assert practice["source"] == (
        f"median of 1 unfinished run of this family and model in {results.root} (so far)"
    )
    assert practice["machine"] == "Test CPU (AVX2), family 26 model 2"
    # without ``unfinished`` (calibrate --no-measure), or without a family and model
    # to match, finished runs only
    alone = costs.store_rates(results, "Test CPU (AVX2)", "family 26 model 2")
    assert "seconds_per_practice_step" not in alone
    assert "seconds_per_practice_step" not in costs.store_rates(
        results, "Test CPU (AVX2)", None, unfinished=True
    )


def _corrupt(results):
    bad = results.runs / "zz-corrupt"
    bad.mkdir(parents=True)
    (bad / "_manifest.json").write_text("{not json")


def test_the_plan_says_which_rates_are_an_unfinished_runs(tmp_path, monkeypatch):
    """Through ``this_cpu_rates`` (what `practice run` estimates with): this machine's
    unfinished maze16 run gives maze16's practice rate, and the plan line says so. A run
    whose manifest does not read gives no rate and the others still do (before, it
    dropped every rate of the store without a word); the plan line names it."""
    monkeypatch.setenv(costs.CACHE_ENV, str(tmp_path / "cache.json"))  # uncalibrated
    monkeypatch.delenv(costs.RATES_ENV, raising=False)
    results = store.Store(tmp_path / "r")
    results.ensure_writable()
    ident = cpu_id()
    if ident is None:  # no family and model on this CPU: no unfinished run can count
        assert costs.this_cpu_rates(store.Store(tmp_path / "none")) == {}
        _corrupt(results)
        assert costs.this_cpu_rates(results) == {}
        assert costs.rates_words(results).endswith("left out: the corrupt manifest of zz-corrupt)")
        return
    m = _unfinished(tmp_path, practice_updates=2000, phase_wall_s={"practice": 1800.0})
    m.sessions = [{"cpu": describe_cpu(*cpu_info()), "cpu_id": ident}]
    _bank(results, [m])
    eff = costs.worker_efficiency() if len(os.sched_getaffinity(0)) > 1 else 1.0
    table = costs.rates(results)
    assert table["seconds_per_practice_step"]["maze16"]["value"] == round(0.9 * eff, 6)
    assert costs.rates_words(results).startswith(
        f"at the rates of this CPU's runs in {results.root} (maze16 so far; elsewhere"
    )
    _corrupt(results)
    got = costs.this_cpu_rates(results)
    assert got["seconds_per_practice_step"]["maze16"]["value"] == round(0.9 * eff, 6)
    words = costs.rates_words(results)
    assert words.startswith(f"at the rates of this CPU's runs in {results.root} (maze16 so far;")
    assert words.endswith("not this machine; left out: the corrupt manifest of zz-corrupt)")
