#!/usr/bin/env bash
# Side-by-side: `freefloat bench learner` and bench/torch_ddpg_bench.py,
# interleaved (so both see the same machine load), REPS times per thread
# count. Both run with the environment's OPENBLAS_CORETYPE/OPENBLAS_L2_SIZE
# removed so OpenBLAS picks its kernel for this CPU in both (pass KEEP_ENV=1
# to keep them). Prints one JSON line per run, with the 1-minute load average.
#   bench/learner_compare.sh BUILD_DIR [SECONDS] [REPS]
set -euo pipefail
build=${1:?usage: bench/learner_compare.sh BUILD_DIR [SECONDS] [REPS]}
secs=${2:-10}
reps=${3:-3}
here=$(cd "$(dirname "$0")" && pwd)
envcmd=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE)
[ "${KEEP_ENV:-0}" = 1 ] && envcmd=(env)
for t in 1 2; do
  for _ in $(seq "$reps"); do
    load=$(cut -d' ' -f1 /proc/loadavg)
    "${envcmd[@]}" "$build/app/freefloat" bench learner --obs-dim 32 --act-dim 6 --batch 128 \
      --threads "$t" --seconds "$secs" | sed "s/}\$/,\"load1\":$load}/"
    load=$(cut -d' ' -f1 /proc/loadavg)
    "${envcmd[@]}" /usr/bin/python3 "$here/torch_ddpg_bench.py" --obs-dim 32 --act-dim 6 \
      --batch 128 --threads "$t" --seconds "$secs" | sed "s/}\$/, \"load1\": $load}/"
  done
done
