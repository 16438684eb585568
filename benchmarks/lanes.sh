#!/usr/bin/env bash
# The compute lanes of issues 37 and 38: two 1-thread lanes from pinned worktrees
# outside the checkout, niced, each a list of `practice run` commands run in turn.
# Lane a (issue 38): the attribution arm (maze8, about 1-2.5 lane-hours a run, so each run
# fits one stretch and is banked), then claim 1's seeds 5-9 (maze8 base and one-step, under
# 1 to 2 lane-hours a run that learns), then the Atari runs of lane b's list (each fits one
# stretch, or two, and is banked), and fig5.10's 16x16 panel at the paper profile last
# (iterative, then one-step, then base: 25 to 50 lane-hours a run, whose 2.8 GB checkpoint
# survives only if the machine's home directory does for many stretches in a row, which it
# did not on 2026-12-22, 12-23 and 12-24, so those runs are the borrowed GPU's,
# benchmarks/gpu_maze16.sh). Lane b (issue 37): the
# Atari runs at the quick profile (100k agent steps): any checkpointed one first (so a
# stretch finishes what the last one began), then claim 2's, Breakout's, the
# sensitivity arm, fig5.12 and fig5.13 (lane a takes the arm last), then the maze16 paper
# runs from the other end of lane a's (base, one-step, iterative). Finished runs are
# skipped, unfinished ones resume from their checkpoints; a run the other lane holds is
# skipped, so two lanes on one list share it. Stop a lane with SIGINT to its python
# process (the run checkpoints and the lane stops), never SIGKILL.
#
# Usage, with the project's virtualenv active:
#   [UNTIL=HH:MM] bash benchmarks/lanes.sh a|b STORE CODE LOG
#   STORE: the working store (import evidence/paper and evidence/atari100k into it first);
#   CODE: a worktree pinned with `git worktree add CODE <commit>`, so that editing the
#   checkout does not change the code of runs in flight; LOG: the lane's log.
# Then bank: practice export --results-dir STORE --to evidence/atari100k --env pong
#   --env breakout --env freeway --snapshots figures   (and --to evidence/paper --env maze16
#   --env maze8 --snapshots figures: snapshots only of the runs an activation figure reads).
# Near a stretch's end, benchmarks/lane_next.sh gives a lane a run from the other's list.
set -u
lane=${1:?usage: lanes.sh a|b STORE CODE LOG}
store=$(cd "${2:?}" && pwd); code=$(cd "${3:?}" && pwd); log=${4:?}
# setsid-started processes sit in their own autogroup, where `nice` alone does not yield
# to the interactive work beside them: lower the group's weight too.
echo 10 > /proc/self/autogroup 2>/dev/null || true
# UNTIL (any time `date -d` reads, e.g. UNTIL=15:20; a bare clock time already past means
# the next day's): each run gets SIGINT at that time
# (it checkpoints, as on Ctrl-C) and the lane stops there, so a stretch of work ends
# with its runs checkpointed without anyone stopping them by hand.
until_s=""
if [ -n "${UNTIL:-}" ]; then
  . "$(dirname "${BASH_SOURCE[0]}")/until.sh"
  until_s=$(until_epoch "$UNTIL" lanes.sh) || exit 2
fi
run() {
  local limit=()
  if [ -n "$until_s" ]; then
    local left=$((until_s - $(date +%s)))
    if [ "$left" -lt 60 ]; then
      echo "$(date -Is) lane $lane: UNTIL=$UNTIL reached, not starting: $*" >> "$log"
      return 1
    fi
    limit=(timeout -s INT "$left")  # never a SIGKILL after it: the checkpoint is written
  fi
  echo "$(date -Is) $*" >> "$log"
  (cd "$code" && PYTHONPATH="$code" nice -n 10 "${limit[@]}" python -m practicecli run "$@" \
    --workers 1 --threads-per-run 1 --device cpu --results-dir "$store") >> "$log" 2>&1
}
echo "$(date -Is) lane $lane: code $(git -C "$code" rev-parse --short HEAD)," \
  "CPU$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)" >> "$log"
resumable() {  # issue 37's unfinished runs in the store, "FIG ENV METHOD SEED" a line
  python - "$store" <<'PY'
import sys
from practicecli.results import store
from practicecli.thesis.atari100k import ARM_FIGURE, GAME_FIGURE
ARM = ARM_FIGURE | {"one-step-practice4x": "arm.practice4x"}
for m in store.Store(sys.argv[1]).manifests():
    if m.profile == "quick" and m.env in GAME_FIGURE and m.status not in ("done", "failed"):
        print(ARM.get(m.method, GAME_FIGURE[m.env]), m.env, m.method, m.seed)
PY
}
resume_first() {  # a checkpointed run goes on before any new one starts (the other lane
  local fig env method seed  # skips the one this lane holds and takes the next)
  while read -r fig env method seed; do
    # the arm's checkpoints are lane b's (see atari below)
    [ "$lane" = a ] && [ "$method" = one-step-practice4x ] && continue
    run "$fig" --env "$env" --method "$method" --seeds "$seed-$seed" --profile quick || return 1
  done < <(resumable)
}
atari() {  # issue 37's list (claim 2's runs first), lane b's and then lane a's. The
  # sensitivity arm's 3-hour runs go first in lane b and last in lane a: one lane carries
  # them across stretches by checkpoint, the other makes runs that finish (and are banked)
  # within a stretch, so a lost home directory costs at most one long run.
  local arm=(run arm.practice4x --method one-step-practice4x --seeds 3 --profile quick)
  resume_first &&
  run fig5.8 --seeds 5 --profile quick &&
  run fig5.9 --seeds 5 --profile quick &&
  run fig5.7 --seeds 5 --profile quick &&
  { [ "$lane" = a ] || "${arm[@]}"; } &&
  run fig5.12 --seeds 5 --profile quick &&
  run fig5.13 --seeds 5 --profile quick &&
  { [ "$lane" = b ] || "${arm[@]}"; }
}
case $lane in
  a)
    run arm.locked --method one-step-locked --profile paper --seeds 5 &&
    run fig5.5 --profile paper --seeds 10 &&
    atari &&
    run fig5.10 --env maze16 --method iterative --profile paper --seeds 5 &&
    run fig5.10 --env maze16 --method one-step --profile paper --seeds 5 &&
    run fig5.10 --env maze16 --method base --profile paper --seeds 5 ;;
  b)  # then the same maze16 runs from the other end, so no core idles once Atari is done
    atari &&
    run fig5.10 --env maze16 --method base --profile paper --seeds 5 &&
    run fig5.10 --env maze16 --method one-step --profile paper --seeds 5 &&
    run fig5.10 --env maze16 --method iterative --profile paper --seeds 5 ;;
  *) echo "lanes.sh: unknown lane '$lane' (valid: a, b)" >&2; exit 2 ;;
esac
