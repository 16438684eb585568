"""What a manifest records of where and when a run ran."""

from __future__ import annotations

import re
from pathlib import Path

from practicecli.results import provenance


def test_a_cpu_is_described_by_its_model_and_the_flags_that_change_kernel_speed():
    flags = frozenset({"avx2", "avx512f", "amx_tile", "sse4_2"})
    assert provenance.describe_cpu("Intel Xeon", flags) == "Intel Xeon (AVX2, AVX-512, AMX)"
    assert provenance.describe_cpu("Old CPU", frozenset({"sse2"})) == "Old CPU"
    model, _ = provenance.cpu_info()
    assert provenance.cpu().startswith(model)


def test_sessions_split_a_runs_wall_time_by_process():
    s1 = {"cpu": "A", "wall_s_before": 0.0}
    s2 = {"cpu": "B", "wall_s_before": 100.0}
    out = provenance.sessions_with_wall([s1, s2], 250.0)
    assert [s["wall_s"] for s in out] == [100.0, 150.0]
    assert provenance.sessions_with_wall([], 5.0) == []
    s = provenance.session(12.3456)
    assert s["wall_s_before"] == 12.346 and re.fullmatch(
        r"\d{4}-\d\d-\d\dT[\d:]{8}[+-]\d{4}", s["started"]
    )
    assert {"torch", "gymnasium", "python"} <= set(provenance.versions())
    # the family and model numbers, read back from /proc/cpuinfo's first processor
    text = Path("/proc/cpuinfo").read_text().split("\n\n")[0]
    fields = dict(ln.split(":", 1) for ln in text.splitlines() if ":" in ln)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    want = f"family {fields['cpu family']} model {fields['model']}"
    assert provenance.cpu_id() == want and s["cpu_id"] == want


def test_a_session_on_cuda_names_its_gpu(monkeypatch):
    import torch

    assert "gpu" not in provenance.session(0.0, "cpu")  # a CPU run names no GPU
    # no GPU here: torch's own lookup is replaced by the name an H100 reports
    asked = []
    monkeypatch.setattr(
        torch.cuda, "get_device_name", lambda d: asked.append(d) or "NVIDIA H100 80GB HBM3"
    )
    s = provenance.session(5.0, "cuda:0")
    assert s["gpu"] == "NVIDIA H100 80GB HBM3" and asked == [torch.device("cuda:0")]
    assert s["cpu"] == provenance.cpu()  # the host's CPU still recorded beside it


def test_a_copy_without_git_takes_its_commit_from_the_environment(tmp_path):
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    pkg = Path(provenance.__file__).resolve().parents[1]
    shutil.copytree(pkg, tmp_path / "practicecli")  # the package alone, no .git above it
    code = "from practicecli.results import provenance; print(provenance.git_commit())"
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "GIT_CEILING_DIRECTORIES": str(tmp_path)}
    env.pop(provenance.COMMIT_ENV, None)

    def ask(**extra):
        r = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, env={**env, **extra},
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        return r.stdout.strip()

    assert ask() == "None"  # no git repository: no commit
    assert ask(PRACTICE_GIT_COMMIT="a" * 40) == "a" * 40
    assert (
        provenance.git_commit()
        == subprocess.run(  # this checkout: git's own answer
            ["git", "rev-parse", "HEAD"], cwd=pkg, capture_output=True, text=True
        ).stdout.strip()
    )
