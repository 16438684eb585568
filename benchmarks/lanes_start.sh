#!/usr/bin/env bash
# Start (or resume) both compute lanes of benchmarks/lanes.sh in one command, setting up
# what a fresh machine lacks: a virtualenv with this checkout installed, a worktree pinned
# at this checkout's HEAD (the lanes' code: editing the checkout does not touch runs in
# flight), and a working store holding the banked runs. Whatever is already there (the
# home directory often comes back between sessions, with its checkpoints) is kept, so
# unfinished runs resume. A lane already running is left alone.
#
# Usage, from the repository root:   bash benchmarks/lanes_start.sh [DIR]   (default ~/lanes)
# With no lane running, a worktree left at another commit is moved to HEAD first
# (KEEP_CODE=1 keeps it where it is). SETUP_ONLY=1 sets up and starts nothing.
# UNTIL=HH:MM (any time `date -d` reads; a clock time already past means tomorrow's): the
# lanes checkpoint their runs and stop then.
# Stop both lanes (each run checkpoints):  pkill -INT -f "python -m practicecli run"
# Then bank: see benchmarks/lanes.sh.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
dir=${1:-$HOME/lanes}
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
if [ -n "${UNTIL:-}" ]; then
  . "$root/benchmarks/until.sh"
  until_s=$(until_epoch "$UNTIL" lanes_start) || exit 2
  export UNTIL; UNTIL=$(date -d "@$until_s" -Is)  # the lanes get the resolved time
fi
if [ ! -x "$dir/venv/bin/python" ]; then
  echo "lanes_start: installing into $dir/venv (a few minutes: torch)"
  python3 -m venv "$dir/venv"
  "$dir/venv/bin/pip" install -q -e "$root[test,docs]" > "$dir/pip.log" 2>&1
fi
head=$(git -C "$root" rev-parse HEAD)
if [ ! -d "$dir/wt/practicecli" ]; then
  git -C "$root" worktree prune
  git -C "$root" worktree add --detach "$dir/wt" "$head"
elif [ "$(git -C "$dir/wt" rev-parse HEAD)" != "$head" ] && [ -z "${KEEP_CODE:-}" ] &&
  ! pgrep -f "lanes.sh [ab] " > /dev/null; then
  # no lane running: the pin moves to this checkout's HEAD (KEEP_CODE=1 keeps it), so the
  # lanes run the newest lane order; checkpointed runs resume under it (each session of a
  # run records its commit in the manifest)
  echo "lanes_start: moving the lanes' code from $(git -C "$dir/wt" rev-parse --short HEAD)"
  git -C "$dir/wt" checkout -q --detach "$head"
fi
if [ ! -d "$dir/store/runs" ]; then
  mkdir -p "$dir/store"
  "$dir/venv/bin/practice" import "$root/evidence/paper" "$root/evidence/atari100k" \
    --results-dir "$dir/store"
fi
echo "lanes_start: code $(git -C "$dir/wt" rev-parse --short HEAD), store $dir/store"
[ -n "${UNTIL:-}" ] && echo "lanes_start: the lanes checkpoint and stop at $UNTIL"
[ -n "${SETUP_ONLY:-}" ] && exit 0
for lane in a b; do
  if pgrep -f "lanes.sh $lane " > /dev/null; then
    echo "lanes_start: lane $lane is already running"
    continue
  fi
  # the worktree's own lanes.sh: bash reads a script as it goes, so the checkout's copy
  # may then be edited while the lanes run
  setsid nohup bash -c ". '$dir/venv/bin/activate' && bash '$dir/wt/benchmarks/lanes.sh' \
    $lane '$dir/store' '$dir/wt' '$dir/$lane.log'" > /dev/null 2>&1 < /dev/null &
  echo "lanes_start: lane $lane started, log $dir/$lane.log"
done
