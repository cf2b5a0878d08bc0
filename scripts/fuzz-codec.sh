#!/usr/bin/env bash
# Coverage-guided fuzzing of the cluster's message codec (libFuzzer, clang,
# ASan + UBSan): builds fuzz/codec_fuzz.cpp in build-fuzz/ and runs it over
# the corpus kept in the tree, fuzz/corpus/codec/ (new inputs that reach new
# code are added there; commit them). Prints one JSON line:
#   {"benchmark":"fuzz_codec","runs":N,"seconds":S,"execs_per_second":R,
#    "corpus_before":A,"corpus_after":B,"crashes":0|1}
# A crash stops the run: libFuzzer writes the input to build-fuzz/crash-* and
# the script exits 1.
#
#   bash scripts/fuzz-codec.sh                 # 1 000 000 inputs
#   bash scripts/fuzz-codec.sh --runs 100000
set -euo pipefail
cd "$(dirname "$0")/.."
runs=1000000
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "fuzz-codec: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if ! command -v clang++ > /dev/null; then
  SUDO=""; if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "fuzz-codec: installing clang (libFuzzer comes with it)" >&2
  $SUDO apt-get update >&2 && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends clang >&2
fi
mkdir -p build-fuzz
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFREEFLOAT_FUZZ=ON -DFREEFLOAT_BUILD_TESTS=OFF -DFREEFLOAT_BUILD_PYTHON=OFF > build-fuzz/build.log 2>&1 \
  || { cat build-fuzz/build.log >&2; exit 1; }
cmake --build build-fuzz --target freefloat_codec_fuzz freefloat_codec_fuzz_seeds >> build-fuzz/build.log 2>&1 \
  || { tail -40 build-fuzz/build.log >&2; exit 1; }
corpus=fuzz/corpus/codec
build-fuzz/fuzz/freefloat_codec_fuzz_seeds "$corpus"
before=$(find "$corpus" -type f | wc -l)
rc=0
(cd build-fuzz && ./fuzz/freefloat_codec_fuzz -runs="$runs" -max_len=8192 -print_final_stats=1 \
  "../$corpus" > fuzz-codec.log 2>&1) || rc=$?
after=$(find "$corpus" -type f | wc -l)
done_line=$(grep -E '^Done [0-9]+ runs in [0-9]+ second' build-fuzz/fuzz-codec.log || true)
executed=$(echo "$done_line" | sed -E 's/^Done ([0-9]+) runs.*/\1/')
seconds=$(echo "$done_line" | sed -E 's/.* in ([0-9]+) second.*/\1/')
crashes=0; [ "$rc" -eq 0 ] || crashes=1
printf '{"benchmark":"fuzz_codec","runs":%s,"seconds":%s,"execs_per_second":%s,"corpus_before":%d,"corpus_after":%d,"crashes":%d}\n' \
  "${executed:-0}" "${seconds:-0}" "$( [ -n "${seconds:-}" ] && [ "${seconds:-0}" -gt 0 ] && echo $(( ${executed:-0} / seconds )) || echo 0)" \
  "$before" "$after" "$crashes"
if [ "$rc" -ne 0 ]; then tail -40 build-fuzz/fuzz-codec.log >&2; exit 1; fi
