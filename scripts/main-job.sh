#!/usr/bin/env bash
# The README's first command: installs what is missing, builds (Release), and
# runs the main job on the embedded defaults.
#
# The main job is a local training run — learner, 2 actors and the evaluator
# as processes on this machine (`freefloat train`) — preceded by a look at the
# environment: an open-loop rollout (spec §7) and the environment benchmark.
# Extra arguments are passed to `freefloat train`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
# Only what the main job runs (and the Python package, for examples/python);
# scripts/test.sh builds the rest.
cmake --build build -j2 --target freefloat_main_job
exec bash scripts/demo.sh "$@"
