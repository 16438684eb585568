"""Issue 40, a new user's first hour, through the real CLI: on a terminal (a pty) and off
it (a pipe, CliRunner)."""

from __future__ import annotations

import json
import os
import pty
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from practicecli.cli import app

runner = CliRunner()


def invoke(*args, env=None):
    return runner.invoke(app, [str(a) for a in args], env=env)


def in_pty(args, cwd, answer=None, prompt=b"Start it?", timeout=120, env=None):
    """Run `python -m practicecli ARGS` with stdin, stdout and stderr on a pseudo
    terminal; type ``answer`` once ``prompt`` shows. (exit code, everything shown)."""
    master, slave = pty.openpty()
    p = subprocess.Popen(
        [sys.executable, "-m", "practicecli", *map(str, args)],
        stdin=slave, stdout=slave, stderr=slave, cwd=cwd, close_fds=True,
        env={**os.environ, "COLUMNS": "200", "NO_COLOR": "1", **(env or {})},
    )  # fmt: skip
    os.close(slave)
    shown, sent, t0 = b"", False, time.monotonic()
    while time.monotonic() - t0 < timeout:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            shown += chunk
        if answer is not None and not sent and prompt in shown:
            os.write(master, answer)
            sent = True
        if not ready and p.poll() is not None:
            break
    p.wait(timeout=30)
    os.close(master)
    return p.returncode, shown.decode(errors="replace").replace("\r\n", "\n")


def test_a_long_plan_asks_first_on_a_terminal_and_no_writes_nothing(tmp_path):
    """Item 2: `practice run fig5.12 --seeds 5` (paper, the default) asks before a plan
    estimated over 12 h, naming the figure and the cheaper profiles with their costs;
    answering no writes nothing and exits 0."""
    rc, shown = in_pty(["run", "fig5.12", "--seeds", 5, "--results-dir", tmp_path / "R"],
                       Path.cwd(), answer=b"n\r")  # fmt: skip
    assert rc == 0, shown
    assert "fig5.12 at profile paper is estimated at" in shown
    assert "cheaper: --profile quick about" in shown and "--profile smoke about" in shown
    assert "not started; nothing was written" in shown
    assert not (tmp_path / "R").exists()


def test_yes_and_off_a_terminal_start_without_asking(tmp_path):
    """Item 2: off a terminal the plan line is printed and it starts; so with --yes on
    one (threshold 0 h here, so that even a tiny smoke run is 'long')."""
    tiny = ["run", "fig5.5", "--method", "base", "--profile", "smoke", "--device", "cpu",
            "--set", "schedule.rl_budget=2"]  # fmt: skip
    r = invoke(*tiny, "--results-dir", tmp_path / "A", env={"PRACTICE_CONFIRM_OVER_H": "0"})
    assert r.exit_code == 0, r.output
    assert "Start it?" not in r.output and "│ done" in r.output
    rc, shown = in_pty([*tiny, "--results-dir", tmp_path / "B", "--yes"], Path.cwd(),
                       env={"PRACTICE_CONFIRM_OVER_H": "0", "PRACTICE_WORKERS": "1"})  # fmt: skip
    assert rc == 0, shown
    assert "Start it?" not in shown and "done" in shown


def test_the_dry_run_names_each_figure_it_plans(tmp_path):
    # an empty store: the plan does not depend on what the checkout's results/ holds
    r = invoke("run", "fig5.12", "fig5.13", "--seeds", 1, "--profile", "quick", "--dry-run",
               "--results-dir", tmp_path / "R")  # fmt: skip
    assert r.exit_code == 0, r.output
    rows = [ln.split("│")[1:3] for ln in r.output.splitlines() if ln.count("│") > 4]
    by_run = {run.strip(): fig.strip() for fig, run in rows}
    assert by_run["breakout/base"] == "fig5.12, fig5.13"  # one run, drawn by both
    assert by_run["freeway/shared"] == "fig5.13"


@pytest.mark.parametrize("bad", ["-1", "twelve", "nan"])
def test_a_bad_confirmation_threshold_is_one_line(bad):
    rc, shown = in_pty(["run", "fig5.5", "--profile", "smoke"], Path.cwd(),
                       env={"PRACTICE_CONFIRM_OVER_H": bad})  # fmt: skip
    assert rc == 2
    assert f"error: PRACTICE_CONFIRM_OVER_H {bad}: must be a number of hours >= 0" in shown
    assert "Traceback" not in shown
    r = invoke("run", "fig5.5", "--profile", "smoke", env={"PRACTICE_CONFIRM_OVER_H": bad})
    assert r.exit_code == 2 and "PRACTICE_CONFIRM_OVER_H" in r.output


def test_ctrl_c_says_at_once_that_it_checkpoints_and_how_long_it_took(tmp_path):
    """Item 5: SIGINT during an Atari run says "checkpointing (N MB)…" before writing
    the checkpoint, then the time it took."""
    import json
    import signal

    root = tmp_path / "R"
    cmd = [sys.executable, "-m", "practicecli", "run", "fig5.7", "--env", "breakout",
           "--method", "base", "--profile", "smoke", "--device", "cpu", "--results-dir",
           root, "--set", "schedule.rl_budget=1000000"]  # fmt: skip
    p = subprocess.Popen(list(map(str, cmd)), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        ms = list(root.glob("runs/*/_manifest.json"))
        if ms and json.loads(ms[0].read_text()).get("status") == "running":
            break
        time.sleep(0.2)
    time.sleep(3)  # into RL training, the replay filling
    p.send_signal(signal.SIGINT)
    _, stderr = p.communicate(timeout=300)
    assert p.returncode == 130, stderr[-2000:]
    lines = stderr.splitlines()
    (announce,) = [i for i, ln in enumerate(lines) if "checkpointing (" in ln]
    assert lines[announce].endswith(" MB)…")
    size = int(lines[announce].split("checkpointing (")[1].split(" MB")[0].replace(",", ""))
    (ckpt,) = root.glob("runs/*/_checkpoint.pt")
    assert abs(ckpt.stat().st_size / 1e6 - size) <= max(2, 0.05 * size)  # about what it said
    first = next(ln for ln in lines if ln.startswith("breakout/base seed 0 [1/1] train"))
    assert first.endswith(" 0/1000000 steps")  # item 10: no "0/s, ETA -" before a rate exists
    done = [ln for ln in lines[announce:] if ln.startswith("interrupted by SIGINT")]
    assert done and " s; rerun the same command to resume" in done[0], stderr[-2000:]


def _plan_total(output: str) -> str:
    (line,) = [ln for ln in output.splitlines() if ", estimated " in ln and " one after " in ln]
    return line.split("estimated ")[1].split(" one after")[0]


def test_bf16_where_it_is_emulated_warns_and_the_estimate_counts_it(monkeypatch):
    """Item 4: a CPU without AVX-512 BF16 or AMX (an AMD EPYC with AVX2 only, say; the
    flags are the one thing a test cannot change, so cpu_info is patched) gets one
    warning line naming the missing instructions, and an estimate 9.1x fp32's."""
    from practicecli.results import provenance
    from practicecli.run import costs
    from practicecli.specs.profiles import resolve

    args = ["run", "fig5.5", "--method", "base", "--profile", "quick", "--dry-run"]
    real = provenance.cpu_info()
    native = bool({"avx512_bf16", "amx_bf16"} & real[1])
    here = invoke(*args, "--precision", "bf16")
    assert ("bf16 is emulated here" in here.output) == (not native), here.output
    monkeypatch.setattr(provenance, "cpu_info", lambda: ("AMD EPYC", frozenset({"avx2"})))
    fp32 = invoke(*args)
    bf16 = invoke(*args, "--precision", "bf16")
    assert fp32.exit_code == bf16.exit_code == 0, bf16.output
    assert "warning" not in fp32.output
    (warning,) = [ln for ln in bf16.output.splitlines() if ln.startswith("warning")]
    assert warning == (
        "warning: --precision bf16 on AMD EPYC, which has no AMX or AVX-512 BF16: bf16 is "
        "emulated here, about 9.1x slower than fp32 (the estimates count it)"
    )
    import dataclasses

    bf16_spec = resolve("maze8", "base", "quick", {"precision": "bf16"})
    fp32_spec = dataclasses.replace(bf16_spec, precision="fp32")  # all else the same
    slow = costs.estimate_seconds(bf16_spec)
    assert slow == pytest.approx(9.1 * costs.estimate_seconds(fp32_spec))  # base: no collect
    assert _plan_total(fp32.output) != _plan_total(bf16.output)
    b = invoke("bench", "update", "--env", "maze8", "--precision", "bf16", "--updates", 1,
               "--rounds", 1, "--compile", "off", "--device", "cpu")  # fmt: skip
    assert b.exit_code == 0, b.output
    assert b.output.startswith("warning: --precision bf16 on AMD EPYC")


@pytest.mark.parametrize(
    "args",
    [
        ["status", "--results-dir", "evidence/paper"],
        ["compare", "base", "one-step", "--env", "maze8", "--results-dir", "evidence/paper"],
        ["list", "--profile", "quick"],
        ["oracle", "fig5.5", "--replicates", "20"],
        ["readings"],
    ],
)
def test_tables_come_as_table_markdown_or_json_alike(args):
    """Item 6: --format table|markdown|json on status, compare, list, oracle, readings."""
    import json

    md = invoke(*args, "--format", "markdown")
    assert md.exit_code == 0, md.output
    lines = md.output.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("| "))
    assert lines[0].startswith("**") and lines[head + 1].startswith("| --- |")
    widths = {ln.count(" | ") for ln in lines[head:] if ln.startswith("| ")}
    assert len(widths) == 1  # every row has the header's cells
    js = invoke(*args, "--format", "json")
    assert js.exit_code == 0, js.output
    rows = json.loads(js.output)
    assert rows and isinstance(rows, list | dict)
    bad = invoke(*args, "--format", "xml")
    assert (
        bad.exit_code == 2 and "--format xml: unknown (valid: table, markdown, json" in bad.output
    )


def test_status_through_a_pipe_prints_at_its_natural_width():
    """Item 6: `practice status | cat`: no column squeezed into "episo…"."""
    r = subprocess.run([sys.executable, "-m", "practicecli", "status", "--results-dir",
                        "evidence/paper"], capture_output=True, text=True, check=True)  # fmt: skip
    assert "…" not in r.stdout
    assert "┃ episodes ┃" in r.stdout
    row = next(ln for ln in r.stdout.splitlines() if "maze8-base" in ln)
    assert "s of wall time on" in row  # the detail column, unwrapped on the same line


def test_the_estimators_of_a_curve_by_hand():
    """Item 9: --estimator mean|median|iqm at each x (one column here, by hand: eight
    seeds 0 0 0 1 2 9 9 9: mean 30/8, median (1+2)/2, IQM the middle four (0+1+2+9)/4)."""
    import numpy as np

    from practicecli.results import stats

    m = np.array([[0, 0, 0, 1, 2, 9, 9, 9]], dtype=float).T
    got = {e: float(stats.curve_band(m, estimator=e)[0][0]) for e in ("mean", "median", "iqm")}
    assert got == {"mean": 3.75, "median": 1.5, "iqm": 3.0}
    _, low, high, count = stats.curve_band(m, estimator="median")
    assert count[0] == 8 and 0 <= low[0] <= 1.5 <= high[0] <= 9


def _manifest(tmp_path, method="one-step", env="maze8", profile="smoke", **counters):
    from practicecli.results import store
    from practicecli.results.rows import Counters
    from practicecli.specs.profiles import resolve

    spec = resolve(env, method, profile)
    return store.Manifest(
        run_id="r", env=env, method=method, config_hash=spec.config_hash, seed=0,
        status="done", spec=spec, counters=Counters(**counters), torch_threads=1,
        sessions=[{"cpu": "Test CPU (AVX2)"}],
    ), spec  # fmt: skip


def test_a_finished_run_records_its_own_rates_by_hand(tmp_path):
    """Item 3: seconds per unit from the run's own phase clocks. maze8 one-step smoke:
    200 collected transitions, 40 practice updates (docs/methods.md's smoke budgets)."""
    from practicecli.run import costs
    from practicecli.run.costs import measured_rates

    m, spec = _manifest(tmp_path, env_step=400,
                        phase_wall_s={"train": 20.0, "practice": 8.0, "collect": 0.5})  # fmt: skip
    counts = costs.step_counts(spec)
    got = measured_rates(m)
    assert got["seconds_per_env_step"] == 20.0 / 400
    assert got["seconds_per_practice_step"] == round(8.0 / counts.practice_grad_steps, 6)
    assert got["seconds_per_collect_step"] == round(0.5 / counts.collect_env_steps, 7)
    assert got["torch_threads"] == 1 and got["cpus"] == ["Test CPU (AVX2)"]
    # Atari: the learning_starts steps (no update) count 1/20, as the estimate does
    m, spec = _manifest(tmp_path, method="base", env="pong", profile="quick", env_step=100_000,
                        phase_wall_s={"train": 3_000.0})  # fmt: skip
    starts = spec.dqn.learning_starts
    assert measured_rates(m)["seconds_per_env_step"] == round(
        3_000.0 / (100_000 - starts + starts / 20), 6
    )
    assert measured_rates(_manifest(tmp_path)[0]) == {}  # no clocks, no rates


def test_the_rates_cache_is_per_machine_and_laid_over_the_packaged_rates(tmp_path, monkeypatch):
    from practicecli.run import costs

    monkeypatch.setenv(costs.CACHE_ENV, str(tmp_path / "cache.json"))
    monkeypatch.delenv(costs.RATES_ENV, raising=False)
    packaged = costs.packaged_rates()
    assert costs.rates() == packaged and "not this machine" in costs.rates_words()
    entry = {"value": 0.5, "machine": costs.machine_key(), "date": "2026-12-21", "source": "t"}
    costs.save_machine_rates({"seconds_per_env_step": {"maze8": entry}})
    data = json.loads((tmp_path / "cache.json").read_text())
    data["machines"]["Another CPU, 64 cores"] = {"seconds_per_env_step": {"maze16": entry}}
    (tmp_path / "cache.json").write_text(json.dumps(data))
    costs.save_machine_rates({"seconds_per_collect_step": entry})  # keeps the other machine
    table = costs.rates()
    assert table["seconds_per_env_step"]["maze8"]["value"] == 0.5
    assert table["seconds_per_env_step"]["maze16"] == packaged["seconds_per_env_step"]["maze16"]
    assert table["seconds_per_collect_step"]["value"] == 0.5
    assert "Another CPU, 64 cores" in json.loads((tmp_path / "cache.json").read_text())["machines"]
    assert costs.rates_words() == (
        f"at this machine's own rates ({costs.machine_key()}, calibrated 2026-12-21)"
    )
    (tmp_path / "cache.json").write_text("{not json")  # a broken cache is no cache
    assert costs.rates() == packaged


def test_store_rates_take_runs_of_this_cpu_and_bring_workers_to_alone(tmp_path, monkeypatch):
    """A 1-thread run on a machine of more cores ran as one of several workers: its rate
    times the worker efficiency is the rate alone. Runs of another CPU do not count."""
    import os

    from practicecli.results import store
    from practicecli.run import costs

    results = store.Store(tmp_path / "r")
    results.ensure_writable()
    for i, (wall, cpu) in enumerate([(20.0, "Test CPU (AVX2)"), (40.0, "Test CPU (AVX2)"),
                                      (30.0, "Test CPU (AVX2)"), (1.0, "Other CPU")]):  # fmt: skip
        m, _ = _manifest(tmp_path, env_step=400, phase_wall_s={"train": wall})
        m.run_id, m.seed, m.sessions = f"run{i}", i, [{"cpu": cpu}]
        d = results.runs / m.run_id
        d.mkdir(parents=True)
        (d / "_manifest.json").write_text(json.dumps(m.to_json()))
    got = costs.store_rates(results, "Test CPU (AVX2)")["seconds_per_env_step"]["maze8"]
    cores = len(os.sched_getaffinity(0))
    eff = costs.worker_efficiency() if cores > 1 else 1.0
    assert got["value"] == round(30.0 / 400 * eff, 6)  # the median of 20, 30, 40 s
    assert got["source"] == f"median of 3 finished runs in {results.root}"


def test_calibrate_without_measuring_learns_from_the_runs_of_this_cpu(tmp_path, copy_smoke_runs):
    """`--no-measure` times nothing: the rates are the store's finished runs' own clocks
    (runs of this CPU only), and a store without such runs is a one-line error that
    writes no cache."""
    from practicecli.results import store

    env = {"PRACTICE_RATES_CACHE": str(tmp_path / "cache.json"), "PRACTICE_RATES": ""}
    store.Store(tmp_path / "none").ensure_writable()  # a store, but with no runs
    empty = invoke("bench", "calibrate", "--no-measure", "--results-dir", tmp_path / "none",
                   env=env)  # fmt: skip
    assert empty.exit_code == 1, empty.output
    assert empty.output.startswith("error: --no-measure: no finished runs made on this CPU")
    assert not (tmp_path / "cache.json").exists()
    copy_smoke_runs(tmp_path / "R", ("base",))
    r = invoke("bench", "calibrate", "--no-measure", "--json", "--results-dir", tmp_path / "R",
               env=env)  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "measured " not in r.output  # nothing was timed
    body = json.loads(next(ln for ln in r.output.splitlines() if ln.startswith("{")))
    sources = {(x["kind"], x["env"]): x["source"] for x in body["rates"]}
    from practicecli.results.provenance import cpu_id

    exact = "of this family and model " if cpu_id() else ""  # the run was made here
    assert sources[("seconds_per_env_step", "maze8")] == (
        f"median of 1 finished run {exact}in {tmp_path / 'R'}"
    )
    assert ("seconds_per_collect_step", "-") not in sources  # a measurement's only
    other = invoke("bench", "calibrate", "--no-measure", "--env", "pong", "--results-dir",
                   tmp_path / "R", env=env)  # fmt: skip
    assert other.exit_code == 1 and "for --env pong" in other.output, other.output


def test_store_rates_prefer_runs_of_this_family_and_model(tmp_path):
    """One CPU name covers CPUs twice apart (EPYC family 23 and 25): where runs recorded
    this family and model, only they count; another family's never; runs from before
    the record only where no exact run gives the rate."""
    import os

    from practicecli.results import store
    from practicecli.run import costs

    results = store.Store(tmp_path / "r")
    results.ensure_writable()
    runs = [  # (env, train seconds for 400 steps, the session's cpu_id)
        ("maze8", 20.0, "family 25 model 1"), ("maze8", 40.0, "family 25 model 1"),
        ("maze8", 80.0, "family 23 model 1"), ("maze8", 1.0, None),
        ("maze16", 60.0, None), ("maze16", 100.0, "family 23 model 1"),
    ]  # fmt: skip
    for i, (env, wall, ident) in enumerate(runs):
        m, _ = _manifest(tmp_path, env=env, env_step=400, phase_wall_s={"train": wall})
        m.run_id, m.seed = f"run{i}", i
        m.sessions = [{"cpu": "Test CPU (AVX2)"} | ({"cpu_id": ident} if ident else {})]
        d = results.runs / m.run_id
        d.mkdir(parents=True)
        (d / "_manifest.json").write_text(json.dumps(m.to_json()))
    eff = costs.worker_efficiency() if len(os.sched_getaffinity(0)) > 1 else 1.0
    got = costs.store_rates(results, "Test CPU (AVX2)", "family 25 model 1")
    maze8 = got["seconds_per_env_step"]["maze8"]
    assert maze8["value"] == round(30.0 / 400 * eff, 6)  # the median of 20 and 40 s only
    assert (
        maze8["source"] == f"median of 2 finished runs of this family and model in {results.root}"
    )
    assert maze8["machine"] == "Test CPU (AVX2), family 25 model 1"
    maze16 = got["seconds_per_env_step"]["maze16"]  # no exact run: the unrecorded one
    assert maze16["value"] == round(60.0 / 400 * eff, 6)
    assert maze16["source"] == f"median of 1 finished run in {results.root}"
    # without a family and model of its own, only the unrecorded runs count
    old = costs.store_rates(results, "Test CPU (AVX2)")["seconds_per_env_step"]
    assert old["maze8"]["value"] == round(1.0 / 400 * eff, 6)


def test_an_uncalibrated_plan_is_estimated_from_the_stores_runs_of_this_cpu(tmp_path):
    """Before any `bench calibrate`, `practice run` estimates at the rates of the store's
    finished runs made on this CPU, where it has some: a Pong base quick run that took
    3,000 s of RL (100,000 steps, the 10,000 before learning starts at 1/20) makes the
    next one 3,000 s, i.e. 50 min; a run of another CPU leaves the packaged rates."""
    import os

    from practicecli.results import store
    from practicecli.results.provenance import cpu_id, cpu_info, describe_cpu

    cores = len(os.sched_getaffinity(0))
    env = {"PRACTICE_RATES_CACHE": str(tmp_path / "cache.json"), "PRACTICE_RATES": ""}
    results = store.Store(tmp_path / "R")
    results.ensure_writable()

    def bank(cpu: str, ident: str | None) -> None:
        m, _ = _manifest(tmp_path, method="base", env="pong", profile="quick",
                         env_step=100_000, phase_wall_s={"train": 3_000.0})  # fmt: skip
        m.run_id, m.seed, m.torch_threads = "pong-base-s7", 7, cores  # ran alone
        m.sessions = [{"cpu": cpu} | ({"cpu_id": ident} if ident else {})]
        (results.runs / m.run_id).mkdir(parents=True, exist_ok=True)
        (results.runs / m.run_id / "_manifest.json").write_text(json.dumps(m.to_json()))

    plan = ("run", "fig5.8", "--env", "pong", "--method", "base", "--seeds", "1",
            "--profile", "quick", "--dry-run", "--results-dir", tmp_path / "R")  # fmt: skip
    bank("Other CPU (AVX2)", "family 1 model 1")
    other = invoke(*plan, env=env)
    assert other.exit_code == 0, other.output
    assert "not this machine (`practice bench calibrate` measures" in other.output
    assert "50 min" not in other.output
    bank(describe_cpu(*cpu_info()), cpu_id())
    mine = invoke(*plan, env=env)
    assert mine.exit_code == 0, mine.output
    line = " ".join(mine.output.split())  # the table's line may wrap
    assert (
        f"1 run, estimated 50 min one after another at the rates of this CPU's finished "
        f"runs in {tmp_path / 'R'} (pong; elsewhere those measured on"
    ) in line, line
    assert not (tmp_path / "cache.json").exists()  # an estimate writes no cache


@pytest.mark.slow
def test_calibrate_measures_this_machine_and_the_estimates_use_it(tmp_path, copy_smoke_runs):
    """Item 3 through the CLI: `practice bench calibrate --env maze8` writes this
    machine's section of the cache; the dry run then names this machine's rates, and a
    finished run in the store counts."""
    from practicecli.specs.profiles import resolve

    SMOKE_CAP = resolve("maze8", "base", "smoke").env.max_episode_steps
    env = {"PRACTICE_RATES_CACHE": str(tmp_path / "cache.json"), "PRACTICE_RATES": ""}
    # an empty store: the checkout's results/ may hold this CPU's finished runs (the
    # README's main job, run before the tests), whose rates the estimates would use
    empty = ("--results-dir", tmp_path / "empty")
    before = invoke("run", "fig5.5", "--profile", "quick", "--dry-run", *empty, env=env)
    assert "not this machine (`practice bench calibrate` measures" in before.output
    copy_smoke_runs(tmp_path / "R", ("base",))
    r = invoke("bench", "calibrate", "--env", "maze8", "--json",
               "--results-dir", tmp_path / "R", "--device", "cpu", env=env)  # fmt: skip
    assert r.exit_code == 0, r.output
    body = json.loads(next(ln for ln in r.output.splitlines() if ln.startswith("{")))
    kinds = {(x["kind"], x["env"]) for x in body["rates"]}
    assert {("seconds_per_env_step", "maze8"), ("seconds_per_practice_step", "maze8"),
            ("seconds_per_collect_step", "-"),
            ("steps_per_episode", f"maze8@{SMOKE_CAP}@eps-per-step")} <= kinds  # fmt: skip
    assert ("seconds_per_env_step", "pong") not in kinds  # only the maze asked for
    assert ("seconds_per_env_step", "maze16") not in kinds
    assert ("seconds_per_practice_step", "breakout") not in kinds
    bad = invoke("bench", "calibrate", "--env", "maze9", env=env)
    assert bad.exit_code == 2 and "--env maze9: unknown environment" in bad.output
    assert all(x["value"] > 0 for x in body["rates"])
    after = invoke("run", "fig5.5", "--profile", "quick", "--dry-run", *empty, env=env)
    assert "at this machine's own rates (" in after.output
    from practicecli.run import costs

    measured = {(x["kind"], x["env"]): x["value"] for x in body["rates"]}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(costs.CACHE_ENV, env["PRACTICE_RATES_CACHE"])
        mp.delenv(costs.RATES_ENV, raising=False)
        table = costs.rates()  # what the estimates now multiply by
    for env_id in ("maze8",):
        assert table["seconds_per_env_step"][env_id]["value"] == pytest.approx(
            measured[("seconds_per_env_step", env_id)]
        )
    # two 1-thread workers side by side against one run on both cores: a speed ratio
    assert 0 < measured[("worker_efficiency", "-")] < 2
    assert table["worker_efficiency"]["value"] == measured[("worker_efficiency", "-")]


def test_the_html_verdict_table_gives_claim_1_its_reason(tmp_path):
    """Item 10: a bare "inconclusive" gets the judged comparison as its "why" (the
    difference and its interval), not the profile and seeds it was judged at."""
    import html
    import re

    page = tmp_path / "report.html"
    r = invoke("report", "--results-dir", "evidence/paper", "--html", page)
    assert r.exit_code == 0, r.output
    table = page.read_text().split('id="verdicts"')[1].split("</table>")[0]
    row = next(tr for tr in table.split("<tr>") if 'href="#claim-1"' in tr)
    why = html.unescape(re.sub("<[^>]+>", "", row.split("<td>")[-1]))
    # the banked store grows (claim 1 goes to 10 seeds), so its numbers are read from the
    # markdown report of the same store: the "why" is claim 1's judged comparison there
    md = invoke("report", "--results-dir", "evidence/paper")
    assert md.exit_code == 0, md.output
    claim1 = md.output.split("## Claim 1 ")[1].split("## Claim 2 ")[0]
    judged = next(ln for ln in claim1.splitlines() if ln.startswith("- maze8 time: "))[2:]
    judged = judged.replace("**", "")  # the page sets the verdict in bold by markup, not stars
    assert why.startswith("maze8 time: one-step median ")
    assert "; difference one-step - base 95% CI [" in why
    assert judged.startswith(why.removesuffix("…")) and len(why) > 60
    assert "provisional" not in why and "profile paper" not in why


def test_a_tables_title_fits_its_width():
    """Item 10: table5.1's title ran past both edges; it wraps inside the table now."""
    import matplotlib.pyplot as plt

    from practicecli.look import plots

    title = "Table 5.1: Hyperparameters for Visual Maze (profile paper, reading eps-per-step)"
    fig, ax = plt.subplots(figsize=(7, 4))
    plots.plot_table(ax, [("Mini-batch size", "50")] * 5, ("Hyperparameter", "Value"), title)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    shown = ax.title.get_window_extent(renderer)
    table = ax.tables[0].get_window_extent(renderer)
    assert "\n" in ax.title.get_text()
    assert shown.x0 >= table.x0 and shown.x1 <= table.x1
    plt.close(fig)


def test_the_top_level_help_gives_the_first_steps_and_uncut_descriptions():
    """Item 10: no command's description cut with "..." and the quickstart epilog."""
    r = subprocess.run([sys.executable, "-m", "practicecli", "--help"], capture_output=True,
                       text=True, env={**os.environ, "COLUMNS": "80"}, check=True)  # fmt: skip
    commands = r.stdout.split("Commands:")[1].split("First steps")[0]
    assert "..." not in commands and "…" not in commands
    assert "practice report --results-dir evidence/paper" in r.stdout
    assert "practice run fig5.5 --seeds 5 --profile quick" in r.stdout


def test_plot_all_on_a_fresh_clone_draws_what_needs_no_runs_and_points_at_the_evidence(
    tmp_path, copy_smoke_runs, monkeypatch
):
    """Item 8: `practice plot all` with an empty results/ draws the tables and pictures,
    names each figure it cannot draw, and ends with where the banked runs are."""
    copy_smoke_runs(tmp_path / "evidence" / "study", ("base",))
    monkeypatch.chdir(tmp_path)
    r = invoke("plot", "all", "--figures-dir", tmp_path / "F")
    assert r.exit_code == 1
    lines = r.output.strip().splitlines()
    assert any(ln.startswith("table5.1") for ln in lines)  # drawn: needs no runs
    assert lines[-2].startswith("13 of 19 could not be drawn: fig5.5, fig5.6, ")
    assert lines[-1] == (
        "results holds no runs, but the banked evidence does: add --results-dir "
        f"{Path('evidence') / 'study'} (maze8 at smoke)"
    )
