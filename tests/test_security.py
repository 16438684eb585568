"""A shared store is data, never code (docs/security.md). Payloads whose unpickling
would create a file are planted in a copy of a real store: in a snapshot, in a
checkpoint and in a checkpoint's environment state; report, plot, export, import, status
and a resuming run each ignore the payload or refuse the file in one line, and the file
is never created. Then imports that would reach outside the store, and `practice verify`."""

from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from practicecli.results import files, integrity, store

REPO = Path(__file__).parents[1]
PAPER = REPO / "evidence" / "paper"


class Payload:
    """Unpickling this creates ``path`` (a stand-in for running any command)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (Path.touch, (Path(self.path),))


def practice(*args: object, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    environ = {k: v for k, v in os.environ.items() if k != "PRACTICECLI_FAULT"} | (env or {})
    cmd = [sys.executable, "-m", "practicecli", *map(str, args)]
    return subprocess.run(cmd, env=environ, capture_output=True, text=True, timeout=900, cwd=REPO)


def one_line_error(proc: subprocess.CompletedProcess[str], code: int = 1) -> str:
    assert proc.returncode == code, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    (line,) = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
    return line


def rewrite_checkpoint(path: Path, change) -> None:  # type: ignore[no-untyped-def]
    """Load our own checkpoint, change it, and write it back with a valid checksum (the
    checksum proves a file whole, not who wrote it)."""
    state = torch.load(path, weights_only=True)
    change(state)
    buf = io.BytesIO()
    torch.save(state, buf)
    path.write_bytes(buf.getvalue())
    digest = hashlib.sha256(buf.getvalue()).hexdigest()
    path.with_name(path.name + ".sha256").write_text(digest + "\n")


@pytest.mark.slow  # a real interrupted smoke run and every command on a planted store
def test_planted_payloads_are_never_unpickled(tmp_path):
    sentinel = tmp_path / "PWNED"
    shared = tmp_path / "shared"
    (shared / "runs").mkdir(parents=True)
    shutil.copy(PAPER / "store.json", shared / "store.json")
    for run in sorted((PAPER / "runs").iterdir()):  # fig6.1's runs: maze8 one-step, base
        if run.name.startswith(("maze8-one-step-67d761f430bb-", "maze8-base-a81ad359af51-")):
            shutil.copytree(run, shared / "runs" / run.name)
    # 1. a snapshot: claim 7 and fig6.1 read it
    snap_run = shared / "runs" / "maze8-one-step-67d761f430bb-s0"
    snap = snap_run / "_snapshots" / "after_initial_practice.pt"
    state = torch.load(snap, weights_only=True)
    state["note"] = Payload(sentinel)
    torch.save(state, snap)
    # whoever plants it can record its hash too: the manifest is theirs as well
    run_dir = store.RunDir(snap_run)
    m = run_dir.manifest()
    assert m is not None
    m.files = integrity.file_hashes(run_dir)
    run_dir.record(m)
    # 2. and 3. checkpoints of a real run in progress: a smoke run stopped by SIGINT
    stopped = practice("run", "fig5.5", "--method", "base", "--profile", "smoke",
                       "--device", "cpu", "--threads-per-run", "1", "--results-dir", shared,
                       env={"PRACTICECLI_FAULT": "INT@train:70"})  # fmt: skip
    assert stopped.returncode == 130, stopped.stderr[-2000:]
    (running,) = [d for d in (shared / "runs").iterdir() if "-base-" in d.name and "smoke" in
                  (d / "_manifest.json").read_text()]  # fmt: skip
    ckpt = running / store.CHECKPOINT
    assert ckpt.exists()
    # the newest checkpoint carries a payload of its own, the previous one a pickled
    # environment state with a payload inside
    shutil.copy(ckpt, running / store.CHECKPOINT_PREV)
    rewrite_checkpoint(
        running / store.CHECKPOINT_PREV,
        lambda s: s.__setitem__(
            "env_state", pickle.dumps([("TimeLimit", {"x": Payload(sentinel)})])
        ),
    )
    rewrite_checkpoint(ckpt, lambda s: s.__setitem__("extra", Payload(sentinel)))
    # Every command, as a user would run it on the shared store
    # the report judges what it can and says claim 7's snapshot was refused
    rep = practice("report", "--results-dir", shared)
    assert rep.returncode == 0 and "Traceback" not in rep.stderr, rep.stderr[-2000:]
    assert "after_initial_practice.pt: refused, it holds more than tensors" in rep.stdout
    line = one_line_error(practice("plot", "fig6.1", "--results-dir", shared,
                                   "--figures-dir", tmp_path / "figs"))  # fmt: skip
    assert "refused, it holds more than tensors" in line
    line = one_line_error(practice("export", "--results-dir", shared, "--to", tmp_path / "ex",
                                   "--snapshots", "conv"))  # fmt: skip
    assert "refused, it holds more than tensors" in line
    assert not (tmp_path / "ex" / "runs").exists() or not any((tmp_path / "ex" / "runs").iterdir())
    # import copies bytes as data: nothing in them is read
    imported = practice("import", shared, "--results-dir", tmp_path / "mine")
    assert imported.returncode == 0, imported.stderr
    status = practice("status", "--results-dir", shared)
    assert status.returncode == 0, status.stderr
    resume = ("run", "fig5.5", "--method", "base", "--profile", "smoke", "--device", "cpu",
              "--threads-per-run", "1", "--results-dir", shared)  # fmt: skip
    line = one_line_error(practice(*resume))
    assert "_checkpoint.pt: written by an older version" in line and "remove it" in line
    # the newest refused, the previous one's pickled environment state is refused too
    ckpt.unlink()
    line = one_line_error(practice(*resume))
    assert "its environment state is pickled" in line and "remove it" in line
    # no flag brings the fallback back: the option is gone
    flagged = practice(*resume, "--trust-checkpoint")
    assert flagged.returncode == 2 and "--trust-checkpoint" in flagged.stderr
    assert not sentinel.exists()


def _store_with_one_run(root: Path) -> Path:
    src = root / "src"
    (src / "runs").mkdir(parents=True)
    shutil.copy(PAPER / "store.json", src / "store.json")
    run = next(d for d in sorted((PAPER / "runs").iterdir()) if d.name.startswith("maze8-base"))
    shutil.copytree(run, src / "runs" / run.name)
    return src / "runs" / run.name


def _listing(root: Path) -> dict[str, str]:
    return {
        p.relative_to(root).as_posix(): files.file_checksum(p) if p.is_file() else "dir"
        for p in sorted(root.rglob("*"))
    }


@pytest.mark.parametrize(
    "case", ["symlinked run", "symlink inside", "fifo", "oversize", "dotdot", "run id"]
)
def test_import_refuses_what_reaches_outside_the_store(tmp_path, cli, case):
    run = _store_with_one_run(tmp_path)
    secret = tmp_path / "secret.txt"
    secret.write_text("not yours")
    if case == "symlinked run":
        real = tmp_path / "elsewhere"
        shutil.move(run, real)
        run.symlink_to(real, target_is_directory=True)
        want = "refused, the run directory is a symlink"
    elif case == "symlink inside":
        (run / "episodes.parquet").unlink()
        (run / "episodes.parquet").symlink_to(secret)
        want = "episodes.parquet: refused, a symlink"
    elif case == "fifo":
        (run / "_snapshots").mkdir(exist_ok=True)
        os.mkfifo(run / "_snapshots" / "x.pt")
        want = "x.pt: refused, not a regular file"
    elif case == "oversize":
        (run / "_snapshots").mkdir(exist_ok=True)
        with open(run / "_snapshots" / "huge.pt", "wb") as fh:
            fh.truncate(integrity.MAX_FILE_BYTES + 1)  # sparse: no disk used
        want = "huge.pt: refused"
    elif case == "dotdot":
        bad = run.parent / "maze8..evil"
        shutil.move(run, bad)
        want = "maze8..evil: refused, not a run directory name"
    else:  # a manifest whose run id would name a place outside the store
        m = json.loads((run / "_manifest.json").read_text())
        m["run_id"] = "../../outside"
        (run / "_manifest.json").write_text(json.dumps(m))
        want = "run_id '../../outside' is not the directory's name"
    # a target store that already holds a run: it must be left exactly as it was
    dest = tmp_path / "dest"
    (dest / "runs").mkdir(parents=True)
    shutil.copy(PAPER / "store.json", dest / "store.json")
    keep = next(d for d in sorted((PAPER / "runs").iterdir()) if d.name.startswith("maze16-base"))
    shutil.copytree(keep, dest / "runs" / keep.name)
    before = _listing(dest)
    res = cli("import", tmp_path / "src", "--results-dir", dest)
    assert res.exit_code == 1, res.output
    (line,) = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert want in line, line
    assert _listing(dest) == before


def test_export_of_a_live_store_skips_the_checkpoint_a_lane_is_writing(tmp_path, cli):
    """A lane writes its checkpoint (~1 GB on Atari) atomically through a temporary
    ``._checkpoint.pt.tmp<pid>``; exporting the store at that moment copies the finished
    runs and names the one in progress. The temporary of any other file is still checked."""
    done = _store_with_one_run(tmp_path)
    live = done.parent / done.name.replace("-s", "-s9")  # a second run, in progress
    shutil.copytree(done, live)
    m = json.loads((live / "_manifest.json").read_text())
    m |= {"run_id": live.name, "status": "interrupted"}
    (live / "_manifest.json").write_text(json.dumps(m))
    for name in ("_checkpoint.pt", "._checkpoint.pt.tmp4242"):  # sparse: no disk used
        with open(live / name, "wb") as fh:
            fh.truncate(integrity.MAX_FILE_BYTES + 1)
    res = cli("export", "--results-dir", tmp_path / "src", "--to", tmp_path / "ex")
    assert res.exit_code == 0, res.output
    assert "1 runs copied" in res.output and f"(unfinished): {live.name}" in res.output
    assert sorted(p.name for p in (tmp_path / "ex" / "runs").iterdir()) == [done.name]
    for name in (".episodes.parquet.tmp7", "._checkpoint.pt.tmpX"):  # not a checkpoint's write
        with open(live / name, "wb") as fh:
            fh.truncate(integrity.MAX_FILE_BYTES + 1)
        res = cli("export", "--results-dir", tmp_path / "src", "--to", tmp_path / "ex2")
        assert res.exit_code == 1, res.output
        (line,) = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
        assert f"{name}: refused" in line and "far beyond" in line, line
        assert not (tmp_path / "ex2" / "runs").exists() or not any(
            (tmp_path / "ex2" / "runs").iterdir()
        )
        (live / name).unlink()
