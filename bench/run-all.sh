#!/usr/bin/env bash
# Runs every benchmark of docs/performance.md once and prints their JSON
# lines (one object per line), preceded by a line describing the machine.
# Usage: bench/run-all.sh [BUILD_DIR] [SECONDS]   (defaults: build 5)
# Measure on a quiet machine: `uptime` load should be well below 1.
set -euo pipefail
build=${1:-build}
secs=${2:-5}
ff="$build/app/freefloat"
printf '{"machine":"%s","cores":%s,"load_1min":%s,"commit":"%s"}\n' \
  "$(lscpu | sed -n 's/^Model name: *//p' | head -1)" "$(nproc)" \
  "$(cut -d' ' -f1 /proc/loadavg)" "$(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
# Environment: 4 envs at 1 and 2 threads (same work, so the ratio is the
# thread scaling), both presets; the JSON reports diverged_episodes and the
# adaptive substeps used (docs/physics.md "Runaway rates").
for physics in default fast; do
  for threads in 1 2; do
    "$ff" bench env --model ffsm6 --scenario reach --seconds "$secs" --physics "$physics" \
      --threads "$threads" --envs 4
  done
done
for threads in 1 2; do
  "$ff" bench learner --obs-dim 32 --act-dim 6 --batch 128 --threads "$threads" --seconds "$secs"
done
"$ff" bench policy --seconds "$secs"
"$ff" bench ingest --seconds "$secs"
# The Python package against the C++ pool and step (docs/python.md), where it is built.
if [ -d "$build/python/freefloat" ]; then
  PYTHONPATH="$build/python" /usr/bin/python3 bench/python_env_bench.py --binary "$ff" --seconds "$secs"
fi
