#!/usr/bin/env bash
# The readings study (docs/readings.md): two chains of 1-thread runs side by side on a
# 2-core CPU, decision-critical runs first, then the iterative arms of step 3. Rows equal
# those of the default `practice run ... --seeds 8 --profile quick --reading R` (two
# 1-thread workers). Finished runs are skipped, so a rerun goes on where it stopped.
# Usage: bash benchmarks/readings_study.sh STORE [CODE] [a|b|both]
#   STORE: the results store; CODE: a checkout to run (default: this one). Pin CODE to a
#   commit (`git worktree add CODE <commit>`) so that editing this checkout while the
#   study runs does not change the code of the runs still to come. The third argument
#   runs one chain only (default: both side by side), leaving the other core free.
# Then: practice export --results-dir STORE --to evidence/readings --snapshots none
set -u
store=${1:?usage: readings_study.sh STORE [CODE] [a|b|both]}
code=${2:-$(cd "$(dirname "$0")/.." && pwd)}
which=${3:-both}
run() { PYTHONPATH="$code" python -m practicecli run "$@" --profile quick --workers 1 \
  --threads-per-run 1 --device cpu --results-dir "$store"; }
chain_a() {
  run fig5.5 --seeds 8 --reading careful --method base
  run fig5.10 --env maze8 --method iterative --seeds 2 --reading freeze-after-first-rl
  run fig5.10 --env maze8 --method iterative --seeds 2 --reading literal
  run fig5.10 --env maze8 --method iterative --seeds 2 --reading literal \
    --set practice.iteration_steps=0
  run fig5.10 --env maze8 --method iterative --seeds 2 --reading literal \
    --set schedule.iteration_frozen=
  run fig5.5 --seeds 8 --reading literal --method base
}
chain_b() {
  run fig5.5 --seeds 8 --reading eps-per-step --method base
  run fig5.5 --seeds 8 --reading eps-per-step --method one-step
  run fig5.5 --seeds 8 --reading literal --method one-step
  run fig5.5 --seeds 8 --reading careful --method one-step
}
case $which in
  a) chain_a > "$store.a.log" 2>&1 ;;
  b) chain_b > "$store.b.log" 2>&1 ;;
  both)
    chain_a > "$store.a.log" 2>&1 &
    chain_b > "$store.b.log" 2>&1 &
    wait ;;
  *) echo "readings_study.sh: unknown chain '$which' (valid: a, b, both)" >&2; exit 2 ;;
esac
