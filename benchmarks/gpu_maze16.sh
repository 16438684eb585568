#!/usr/bin/env bash
# Issue 38's maze16 runs at the paper profile on a borrowed GPU, in one device call.
# A maze16 paper run takes more than 25 lane-hours on a 2-core CPU and its checkpoint is
# 2.8 GB (it cannot come back from the device), so the device makes whole runs only:
# iterative first, then one-step, then base (the issue's order), each method's seeds from
# the top (4, 3, 2, 1, 0) while the CPU lane goes up from seed 0; seeds already banked in
# evidence/paper are skipped. At DEADLINE_S seconds the runs in flight are stopped by
# SIGINT (each checkpoints into the store) and the finished runs come back as one file.
# The store is results-gpu/ in the device's copy of the checkout (ignored by git, so a
# warm machine keeps it between calls): the same command again, while the machine is still
# held, resumes the runs the deadline stopped; they are lost once it is given back.
#
#   here, once:   bash benchmarks/gpu_wheels.sh          (gymnasium and ale-py, into .whl/)
#   device call:  command "PRACTICE_GIT_COMMIT=<HEAD's sha> bash benchmarks/gpu_maze16.sh",
#                 carry [".whl"], timeout_s 600 (the copy there may lack .git: the
#                 manifests take the commit from PRACTICE_GIT_COMMIT then)
#   then here:    mkdir -p /tmp/g && tar xzf FILES_AT/maze16_runs.tar.gz -C /tmp/g &&
#                 practice import /tmp/g --results-dir evidence/paper &&
#                 practice verify --results-dir evidence/paper
#   (and `practice import evidence/paper --results-dir ~/lanes/store`, so the lane skips
#   them; an unfinished lane run of a seed banked this way is then deleted from the store)
#
# Settings (environment): DEADLINE_S (540: inside the call's 600 s with the export),
# STORE (results-gpu),
# WORKERS (2 runs at once on the one GPU: each run's kernels are small, so two overlap),
# DEVICE (cuda), PROFILE (paper), METHODS ("iterative one-step base"), SEEDS (4,3,2,1,0),
# PYTHON (python3), WHEELS (.whl). `DEVICE=cpu PROFILE=smoke WHEELS=none PYTHON=python`
# tries the whole flow here.
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1
out=${OUT:-benchmarks/out/gpu_maze16}
mkdir -p "$out"
deadline=$((SECONDS + ${DEADLINE_S:-540}))
device=${DEVICE:-cuda}
profile=${PROFILE:-paper}
py=${PYTHON:-python3}
log="$out/maze16.log"
wheels=${WHEELS:-.whl}
if ls "$wheels"/*.whl > /dev/null 2>&1; then  # the wheels the device image lacks
  "$py" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
    --target /tmp/site "$wheels"/*.whl || exit 1
  export PYTHONPATH="/tmp/site${PYTHONPATH:+:$PYTHONPATH}"
fi
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}" PYTHONUNBUFFERED=1
practice() { "$py" -m practicecli "$@"; }
{ nvidia-smi --query-gpu=name,memory.total --format=csv,noheader 2> /dev/null || echo "no GPU"
  echo "code ${PRACTICE_GIT_COMMIT:-$(git rev-parse HEAD 2> /dev/null)}, device $device," \
    "profile $profile"
} | tee "$out/gpu.txt"
store=${STORE:-results-gpu}
# the banked runs (skipped; an earlier call's are there already, with identical rows)
practice import evidence/paper --results-dir "$store" > /dev/null || exit 1
before=$(ls evidence/paper/runs)  # every run not banked comes back, an earlier call's too
for method in ${METHODS:-iterative one-step base}; do
  left=$((deadline - SECONDS))
  [ "$left" -gt 30 ] || break
  echo "$(date -Is) $method: $left s left" | tee -a "$log"
  timeout -s INT "$left" "$py" -m practicecli run fig5.10 --env maze16 --method "$method" \
    --profile "$profile" --seeds "${SEEDS:-4,3,2,1,0}" --device "$device" \
    --workers "${WORKERS:-2}" --yes --results-dir "$store" >> "$log" 2>&1
  rc=$?
  echo "$(date -Is) $method: exit $rc" | tee -a "$log"
  [ "$rc" -eq 0 ] || break  # stopped at the deadline (130) or failed: no next method
done
export_dir=$(mktemp -d)
# no activation figure reads maze16's snapshots: rows, step logs and manifests only
practice export --results-dir "$store" --to "$export_dir" --env maze16 --snapshots figures \
  > /dev/null || exit 1
new=()
for run in $(ls "$export_dir/runs"); do
  grep -qx "$run" <<< "$before" || new+=("runs/$run")
done
if [ "${#new[@]}" -gt 0 ]; then
  tar czf "$out/maze16_runs.tar.gz" -C "$export_dir" store.json "${new[@]}" 2> /dev/null ||
    tar czf "$out/maze16_runs.tar.gz" -C "$export_dir" "${new[@]}"
fi
echo "finished here: ${#new[@]} run(s): ${new[*]:-none}" | tee -a "$log"
practice status --results-dir "$store" --format markdown 2> /dev/null | grep maze16 |
  grep -v quick >> "$log"
tail -n 5 "$log"
