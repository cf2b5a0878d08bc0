#!/usr/bin/env bash
# Installs every build and test dependency of freefloat from Debian 12 packages.
# Idempotent: packages already present are left alone, and apt-get is only
# called when something is missing. Run as root (or with sudo available).
set -euo pipefail

packages=(
  build-essential cmake pkg-config ninja-build
  libeigen3-dev            # linear algebra (envs, policy, learner, bridge)
  libopenblas-dev          # fast float GEMMs for the learner (runtime AVX2/AVX-512 dispatch)
  libzmq3-dev cppzmq-dev   # transport
  libprotobuf-dev protobuf-compiler  # messages and snapshots
  libode-dev               # rigid-body physics
  libceres-dev             # IK and payload identification (bridge)
  libgtest-dev libgmock-dev  # tests
  libcli11-dev             # command line
  libyaml-cpp-dev          # configs
  nlohmann-json3-dev       # JSON output (benchmarks, metrics)
  clang-format
  python3-onnx python3-opencv python3-numpy  # policy export tests (ONNX checker, OpenCV evaluator)
  libjs-chart.js libjs-three chromium  # reports: Chart.js + three.js embedded at build time (MIT); headless browser test
  pybind11-dev python3-dev python3-pytest  # the Python module (python/) and its tests
  python3-torch            # examples/python: TD3 in PyTorch on freefloat.EnvPool
  docker-compose           # deploy tests: `docker-compose config` validates deploy/docker-compose.yml (no engine needed)
  prometheus               # promtool: deploy tests check deploy/prometheus/ and unit-test the alert rules
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
# Only promtool is wanted from the prometheus package: the server it installs
# and (under systemd) starts is stopped and disabled again, so no Prometheus
# is left listening on :9090 unasked.
if [[ " ${missing[*]} " == *" prometheus "* ]] && command -v systemctl > /dev/null &&
  systemctl list-unit-files prometheus.service > /dev/null 2>&1; then
  $SUDO systemctl disable --now prometheus.service > /dev/null 2>&1 || true
  echo "install-deps: prometheus.service stopped and disabled (only promtool is used)"
fi
echo "install-deps: done"
