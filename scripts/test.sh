#!/usr/bin/env bash
# The README's test command: installs what is missing, builds (Release) and
# runs the whole test suite (labels fast-unit, fast-integration, slow; ctest -L takes a
# regular expression: `-L fast` runs the fast set only, `-L unit` its unit tests).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j2
ctest --test-dir build --output-on-failure --timeout 1800 -j2 "$@"
