#!/usr/bin/env bash
# Give a lane other work: run one `practice run` command in lane a or b, with the lanes'
# flags, code, store and log (benchmarks/lanes.sh), either now or once a given run is done.
# For a stretch's end game, where the lane's own next run cannot finish before UNTIL but a
# run from the other lane's list (claim 1's maze8 seeds, say) can.
#
# Usage, from anywhere (the lanes' virtualenv is activated here):
#   UNTIL=HH:MM bash benchmarks/lane_next.sh LANE [--after RUN_ID FIG] -- RUN ARGS...
# --after RUN_ID FIG: wait until run RUN_ID is done in the store (or the lane's
#   `practice run FIG` has exited), then SIGINT that `practice run FIG` (it has gone on to
#   its next run, which checkpoints at once and resumes later) and wait for it to exit.
#   FIG must be a figure only that lane is running: every `practice run FIG` gets the SIGINT.
# Then `practice run RUN ARGS` runs in the lane until UNTIL (SIGINT: it checkpoints).
# DIR (default ~/lanes) is where benchmarks/lanes_start.sh set the lanes up.
# Example: after Freeway base seed 4, lane b makes claim 1's seeds until 01:34:
#   nohup setsid env UNTIL=01:34 bash benchmarks/lane_next.sh b \
#     --after freeway-base-63e56e994dc3-s4 fig5.9 -- fig5.5 --profile paper --seeds 10 \
#     > ~/lanes/next_b.out 2>&1 < /dev/null &
set -u
usage="usage: UNTIL=HH:MM lane_next.sh a|b [--after RUN_ID FIG] -- RUN ARGS..."
lane=${1:-}
case $lane in
  a | b) shift ;;
  *) echo "lane_next.sh: unknown lane '$lane' (valid: a, b); $usage" >&2; exit 2 ;;
esac
after="" fig=""
if [ "${1:-}" = "--after" ]; then
  [ $# -ge 3 ] || { echo "lane_next.sh: --after needs RUN_ID and FIG; $usage" >&2; exit 2; }
  after=$2 fig=$3; shift 3
fi
[ "${1:-}" = "--" ] && [ $# -ge 2 ] || { echo "lane_next.sh: no run given after --; $usage" >&2; exit 2; }
shift
[ -n "${UNTIL:-}" ] || { echo "lane_next.sh: UNTIL is not set; $usage" >&2; exit 2; }
. "$(dirname "${BASH_SOURCE[0]}")/until.sh"
until_s=$(until_epoch "$UNTIL" lane_next.sh) || exit 2
dir=${DIR:-$HOME/lanes}
store=$dir/store code=$dir/wt log=$dir/$lane.log
[ -d "$store/runs" ] && [ -d "$code/practicecli" ] && [ -x "$dir/venv/bin/python" ] ||
  { echo "lane_next.sh: no lanes set up in $dir (run benchmarks/lanes_start.sh)" >&2; exit 1; }
. "$dir/venv/bin/activate"
echo 10 > /proc/self/autogroup 2> /dev/null || true  # as in lanes.sh: yield to interactive work
if [ -n "$after" ]; then
  pattern="^python -m practicecli run $fig( |$)"
  manifest=$store/runs/$after/_manifest.json
  until [ -f "$manifest" ] && grep -q '"status": "done"' "$manifest"; do
    pgrep -f "$pattern" > /dev/null || break
    sleep 15
  done
  pkill -INT -f "$pattern"
  while pgrep -f "$pattern" > /dev/null; do sleep 5; done
fi
left=$((until_s - $(date +%s)))
if [ "$left" -lt 60 ]; then
  echo "$(date -Is) lane $lane: UNTIL=$UNTIL reached, not starting: $*" >> "$log"
  exit 0
fi
echo "$(date -Is) $* (lane $lane, lane_next.sh, until $(date -d "@$until_s" -Is))" >> "$log"
cd "$code" && PYTHONPATH="$code" nice -n 10 timeout -s INT "$left" python -m practicecli run \
  "$@" --workers 1 --threads-per-run 1 --device cpu --results-dir "$store" >> "$log" 2>&1
