#!/usr/bin/env bash
# Every figure of docs/performance.md, on this machine, one after the other (nothing else
# may run meanwhile: two timings at once on 2 cores spoil both), then the tables.
# Usage, from the repository root with `pip install -e ".[bench]"`:  bash benchmarks/cpu_suite.sh
# Each JSON records its machine (CPU model and flags, cores, threads, torch) and date.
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
done > "$out/update.jsonl"
practice bench practice --env maze8 --env maze16 --env pong --env breakout --env freeway \
  --device "$dev" --steps 5 --rounds 3 --json > "$out/practice.json"
python benchmarks/practice_parts.py --env maze16 --env breakout --threads 1 --threads 2 \
  --out "$out/practice_parts.jsonl" > /dev/null
python benchmarks/huge_pages.py --rounds 3 --updates 30 --out "$out/huge_pages.json" > /dev/null
for precision in fp32 bf16; do
  practice bench throughput --env maze8 --steps 3000 --device "$dev" --precision "$precision" --json
done > "$out/throughput_maze8.jsonl"
for capacity in 20000 220000; do
  practice bench replay --env breakout --capacity "$capacity" --json
done > "$out/replay_breakout.jsonl"
practice bench memory --json > "$out/memory.json"
python benchmarks/kill_resume.py fig5.5 --method base --kills 6 --out "$out/kill_resume_fig5.5_quick.json" > /dev/null
python benchmarks/render_performance.py
echo "total: $((SECONDS - start)) s"
