#!/usr/bin/env bash
# Every figure of the README's Performance section, on this machine, one after the other
# (nothing else may run meanwhile: two timings at once on 2 cores spoil both).
# Usage, from the repository root with `pip install -e ".[bench]"`:  bash benchmarks/cpu_suite.sh
set -euo pipefail
out="${OUT:-benchmarks/out}"
mkdir -p "$out"
dev="${DEVICE:-cpu}"
start=$SECONDS
python benchmarks/vs_sb3.py --steps 20000 --rounds 2 --out "$out/vs_sb3_breakout.json"
for env in breakout maze8; do
  for precision in fp32 bf16; do
    practice bench update --env "$env" --device "$dev" --precision "$precision" --json
  done
done | tee "$out/update.jsonl"
practice bench practice --env maze8 --env maze16 --env pong --env breakout --env freeway \
  --device "$dev" --steps 5 --rounds 3 --json | tee "$out/practice.json"
for precision in fp32 bf16; do
  practice bench throughput --env maze8 --steps 3000 --device "$dev" --precision "$precision" --json
done | tee "$out/throughput_maze8.jsonl"
echo "total: $((SECONDS - start)) s"
