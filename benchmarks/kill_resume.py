"""Kill a real run with SIGKILL at random moments, rerun it each time, compare.

Runs ``practice run TARGET --seeds 1 --profile quick --device cpu`` once without
interruption, then again in a second results directory, killing it with SIGKILL
``--kills`` times after a random number of seconds and rerunning the same command
each time, and finally letting it finish. Prints, as JSON, whether every run's
episode rows and step rows are identical to the uninterrupted ones.

    python benchmarks/kill_resume.py fig5.5 --kills 12

The checkpoint interval is lowered with ``--set checkpoint_interval_s=...`` (a field
that is not part of a run's identity), so that kills land between checkpoints.
"""

from __future__ import annotations

import argparse
import json
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd


def command(
    target: str, results: Path, profile: str, interval: float, method: str | None
) -> list[str]:
    only = ["--method", method] if method else []
    return [*_base(target, results, profile, interval), *only]


def _base(target: str, results: Path, profile: str, interval: float) -> list[str]:
    return [
        sys.executable,
        "-m",
        "practicecli",
        "run",
        target,
        "--seeds",
        "1",
        "--profile",
        profile,
        "--device",
        "cpu",
        "--results-dir",
        str(results),
        "--set",
        f"checkpoint_interval_s={interval}",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("target", nargs="?", default="fig5.5")
    ap.add_argument("--kills", type=int, default=12)
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--interval", type=float, default=20.0, help="checkpoint interval, s")
    ap.add_argument("--min-delay", type=float, default=15.0)
    ap.add_argument("--max-delay", type=float, default=90.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--work", type=Path, default=None, help="keep the stores here")
    ap.add_argument("--method", default=None, help="only this method's run")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    work = args.work or Path(tempfile.mkdtemp(prefix="kill-resume-"))
    ref, killed = work / "ref", work / "killed"
    t0 = time.monotonic()
    subprocess.run(
        command(args.target, ref, args.profile, args.interval, args.method),
        check=True,
        capture_output=True,
    )
    ref_s = time.monotonic() - t0
    kills = []
    t1 = time.monotonic()
    while len(kills) < args.kills:
        delay = rng.uniform(args.min_delay, args.max_delay)
        log = work / f"attempt{len(kills)}.log"
        with open(log, "w") as fh:
            proc = subprocess.Popen(
                command(args.target, killed, args.profile, args.interval, args.method),
                stdout=subprocess.DEVNULL,
                stderr=fh,
            )
            try:
                proc.wait(timeout=delay)
                break  # finished before the kill
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        resumed = [ln.strip() for ln in log.read_text().splitlines() if "resuming" in ln]
        kills.append({"after_s": round(delay, 1), "rc": proc.returncode, "resumed": resumed})
    final = subprocess.run(
        command(args.target, killed, args.profile, args.interval, args.method),
        capture_output=True,
        text=True,
    )
    killed_s = time.monotonic() - t1
    runs = []
    for d in sorted((ref / "runs").iterdir()):
        if not d.is_dir():
            continue
        other = killed / "runs" / d.name
        same = {}
        for name in ("episodes.parquet", "_steps.parquet"):
            a, b = pd.read_parquet(d / name), pd.read_parquet(other / name)
            same[name] = bool(a.equals(b))
        manifest = json.loads((other / "_manifest.json").read_text())
        runs.append(
            {
                "run": d.name,
                "rows": len(pd.read_parquet(d / "episodes.parquet")),
                "status": manifest["status"],
                **same,
            }
        )
    from practicecli.bench.speed import machine
    from practicecli.results.provenance import git_commit

    result = {
        "target": args.target,
        "profile": args.profile,
        "method": args.method,
        "machine": machine(),
        "git_commit": git_commit(),
        "kills": kills,
        "final_rc": final.returncode,
        "uninterrupted_s": round(ref_s),
        "killed_total_s": round(killed_s),
        "runs": runs,
        "identical": all(r["episodes.parquet"] and r["_steps.parquet"] for r in runs),
    }
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
