#!/usr/bin/env bash
# Issue 17's maze runs (docs/results.md, "The paper profile"): two lanes of 1-thread runs
# side by side on a 2-core CPU, under the default reading. Lane a: fig5.5 (maze8 base and
# one-step) and fig5.10's 8x8 iterative at the paper profile, then lane b's list. Lane b:
# fig5.10's 16x16 panel at the quick profile (at paper it would take about 36 h with two
# workers; see docs/reproduce.md), then fig5.5 at paper under `literal`, then lane a's.
# Finished runs are skipped and unfinished ones resume from their checkpoints, so a rerun
# goes on where it stopped; stop it with SIGINT (each run checkpoints and the lane
# stops), never SIGKILL.
# Usage, with the project's virtualenv active:
#   bash benchmarks/paper_runs.sh STORE [CODE] [a|b|both]
#   STORE: the results store (import evidence/paper into it first); CODE: a checkout to
#   run (default: this one), pinned with `git worktree add CODE <commit>` so that editing
#   this checkout does not change the code of runs still to come.
# Then: practice export --results-dir STORE --to evidence/paper
# Each run starts in CODE: `python -m` puts the working directory first on sys.path,
# ahead of PYTHONPATH, so a run started elsewhere would import that directory's code
# (until 2026-12-17 the lanes ran from the main checkout and so ran its code; each
# manifest's git_commit, and since then each session's commit, says which).
set -u
store=${1:?usage: paper_runs.sh STORE [CODE] [a|b|both]}
which=${3:-both}
case $which in a|b|both) ;; *)
  echo "paper_runs.sh: unknown lane '$which' (valid: a, b, both)" >&2; exit 2 ;;
esac
mkdir -p "$store" && store=$(cd "$store" && pwd)
code=$(cd "${2:-$(dirname "$0")/..}" && pwd)
run() { (cd "$code" && PYTHONPATH="$code" python -m practicecli run "$@" --seeds 5 \
  --workers 1 --threads-per-run 1 --device cpu --results-dir "$store"); }
echo "$(date -Is) lanes $which: code $(git -C "$code" rev-parse --short HEAD) in $code," \
  "CPU$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)" \
  | tee -a "$store.a.log" >> "$store.b.log"
# A lane stops at the first command that does not finish (SIGINT: 130), so stopping the
# runs stops the lanes instead of starting their next figure. A lane that has done its
# own figures goes on with the other's: a run the other lane holds is locked, so it is
# skipped (exit 0), and each run is made once, by whichever lane reaches it first.
paper() {
  run fig5.5 --profile paper || return
  run fig5.10 --env maze8 --method iterative --profile paper
}
small() {
  run fig5.10 --env maze16 --profile quick || return
  run fig5.5 --profile paper --reading literal  # how much the verdict owes the reading
}
lane_a() { paper && small; }
lane_b() { small && paper; }
case $which in
  a) lane_a >> "$store.a.log" 2>&1 ;;
  b) lane_b >> "$store.b.log" 2>&1 ;;
  both)
    lane_a >> "$store.a.log" 2>&1 &
    lane_b >> "$store.b.log" 2>&1 &
    wait ;;
esac
