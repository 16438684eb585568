#!/usr/bin/env bash
# The wheels a borrowed GPU machine lacks, for benchmarks/gpu_maze16.sh and gpu_check.sh:
# its image has Python 3.12 with torch, numpy, pandas, pyarrow, scipy, matplotlib, typer,
# rich and opencv, but not gymnasium or ale-py, and it cannot reach PyPI. This downloads
# them here into .whl/ (about 3.6 MB; ignored through .git/info/exclude, so it travels only
# when the device call names it in `carry`).
# Usage, from the repository root:  bash benchmarks/gpu_wheels.sh
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
git_dir=$(git rev-parse --git-dir)
mkdir -p "$git_dir/info" .whl
grep -qx "/.whl/" "$git_dir/info/exclude" 2> /dev/null || echo "/.whl/" >> "$git_dir/info/exclude"
# the versions this project is tested with (pip list in its own virtualenv)
for pkg in ale-py==0.12.1 gymnasium==1.4.0 farama-notifications==0.0.6; do
  python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
    --implementation cp --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
    --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d .whl "$pkg"
done
ls -l .whl
