#!/usr/bin/env bash
# End-to-end test of the docker deployment (docs/deployment.md):
#   1. the offline base image (docker/build-base-image.sh: debootstrap + docker import),
#   2. the project image (docker/Dockerfile on that base),
#   3. `docker-compose up` of deploy/docker-compose.yml: 1 learner, 3 actors,
#      1 evaluator on deploy/config/smoke.yaml,
#   4. checks, through `freefloat status` and the learner's /metrics, that
#      transitions from all three actors arrived, and that a snapshot was
#      written and evaluated; pulls the snapshot out and verifies it,
#   5. kills one actor container and checks that the learner carries on,
#   6. tears everything down (containers, network, volumes), and prints how
#      long each phase took.
#
# Usage: scripts/e2e-docker.sh [--from-head] [--rebuild-base] [--image TAG] [--keep] [--timeout S]
#   --from-head     build the project image from `git archive HEAD` (the committed
#                   tree) instead of the working tree
#   --rebuild-base  rebuild the base image even when freefloat/bookworm-base exists
#   --image TAG     skip steps 1-2 and run the fleet on this existing image (a
#                   rerun of the fleet checks without the long image build)
#   --keep          leave the fleet running at the end (tear down by hand:
#                   docker-compose -p freefloat-e2e -f deploy/docker-compose.yml down -v)
#   --timeout S     seconds to wait for each check (default 300)
# Exit status: 0 passed, 1 failed, 2 usage, 77 skipped: no Docker engine
# answers and none could be started here (the reason is printed).
#
# With no engine running and root available, it starts `dockerd` itself (no
# systemd needed) with its state under ${FREEFLOAT_E2E_DOCKER_ROOT:-/var/lib/docker}
# and stops it at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

from_head=0 rebuild_base=0 keep=0 timeout=300 given_image=
while [ $# -gt 0 ]; do
  case "$1" in
    --from-head) from_head=1; shift ;;
    --rebuild-base) rebuild_base=1; shift ;;
    --keep) keep=1; shift ;;
    --image) given_image="$2"; shift 2 ;;
    --timeout) timeout="$2"; shift 2 ;;
    -h|--help) sed -n '2,28p' "$0"; exit 0 ;;
    *) echo "e2e-docker: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

SKIP=77
t0=$(date +%s)
phase_start=$t0
timings=()
phase() {  # phase NAME: closes the previous phase's timer
  local now; now=$(date +%s)
  timings+=("$1 $((now - phase_start)) s")
  echo "e2e-docker: [$((now - t0)) s] $1 done ($((now - phase_start)) s)"
  phase_start=$now
}
skip() { echo "e2e-docker: SKIPPED: $*" >&2; exit $SKIP; }
fail() {
  echo "e2e-docker: FAILED: $*" >&2
  if [ -n "${compose_up:-}" ]; then
    echo "---- docker-compose ps / logs (last 40 lines each) ----" >&2
    dc ps >&2 || true
    dc logs --no-color --tail 40 >&2 || true
  fi
  exit 1
}

command -v docker >/dev/null || skip "no docker client (apt-get install docker.io)"
command -v docker-compose >/dev/null || skip "no docker-compose (apt-get install docker-compose)"

work=$(mktemp -d /tmp/freefloat-e2e.XXXXXX)
started_dockerd=""
cleanup() {
  local rc=$?
  if [ -n "${compose_up:-}" ] && [ "$keep" = 0 ]; then
    dc down -v --remove-orphans >/dev/null 2>&1 || true
  fi
  if [ -n "$started_dockerd" ]; then
    kill "$started_dockerd" 2>/dev/null || true
    wait "$started_dockerd" 2>/dev/null || true
  fi
  rm -rf "$work"
  exit $rc
}
trap cleanup EXIT

# --- 0. a Docker engine ---------------------------------------------------
if ! docker info >/dev/null 2>&1; then
  command -v dockerd >/dev/null || skip "no engine answers (DOCKER_HOST=${DOCKER_HOST:-default}) and dockerd is not installed"
  [ "$(id -u)" -eq 0 ] || skip "no engine answers and starting dockerd needs root"
  echo "e2e-docker: no engine answers; starting dockerd (log: $work/dockerd.log)"
  sock="$work/docker.sock"
  dockerd --data-root "${FREEFLOAT_E2E_DOCKER_ROOT:-/var/lib/docker}" --exec-root "$work/exec" \
    --pidfile "$work/dockerd.pid" --host "unix://$sock" >"$work/dockerd.log" 2>&1 &
  started_dockerd=$!
  export DOCKER_HOST="unix://$sock"
  for _ in $(seq 60); do
    docker info >/dev/null 2>&1 && break
    kill -0 "$started_dockerd" 2>/dev/null || break
    sleep 0.5
  done
  if ! docker info >/dev/null 2>&1; then
    tail -n 15 "$work/dockerd.log" >&2 || true
    started_dockerd=""
    skip "dockerd did not start (its last log lines are above)"
  fi
fi
# Containers need a network to the Debian mirror for the image builds.
echo "e2e-docker: engine $(docker version --format '{{.Server.Version}}' 2>/dev/null), $(docker-compose version --short 2>/dev/null || echo compose)"
phase "engine"

if [ -n "$given_image" ]; then
  image=$given_image
  base=freefloat/bookworm-base:latest
  docker image inspect "$image" >/dev/null 2>&1 || fail "--image $image: no such image"
  echo "e2e-docker: --image $image: base and project image builds skipped"
else
# --- 1. base image, offline ------------------------------------------------
base=freefloat/bookworm-base:latest
if [ "$rebuild_base" = 1 ] || ! docker image inspect "$base" >/dev/null 2>&1; then
  if ! command -v debootstrap >/dev/null; then  # a Debian package; only this step needs it
    echo "e2e-docker: installing debootstrap (apt-get)"
    apt-get update >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends debootstrap >/dev/null ||
      fail "debootstrap is missing and could not be installed (apt-get install debootstrap)"
  fi
  bash docker/build-base-image.sh --tag "$base" || fail "docker/build-base-image.sh"
else
  echo "e2e-docker: $base exists (--rebuild-base to rebuild it)"
fi
phase "base image"

# --- 2. project image ------------------------------------------------------
image=freefloat:e2e
context="$repo"
if [ "$from_head" = 1 ]; then
  context="$work/context"
  mkdir -p "$context"
  git archive HEAD | tar -x -C "$context"
fi
docker build -f "$context/docker/Dockerfile" --build-arg BASE_IMAGE="$base" -t "$image" "$context" \
  || fail "docker build of docker/Dockerfile"
docker run --rm "$image" freefloat --version || fail "the image does not run freefloat --version"
[ "$(docker run --rm "$image" id -u)" != 0 ] || fail "the image runs as root"
phase "project image"
fi

# --- 3. the fleet ------------------------------------------------------------
# Free host ports for the learner (3 consecutive) and /metrics.
free_base() {
  local p
  for p in $(seq 25555 10 25955); do
    if ! (exec 3<>/dev/tcp/127.0.0.1/$p) 2>/dev/null && ! (exec 3<>/dev/tcp/127.0.0.1/$((p + 1))) 2>/dev/null \
      && ! (exec 3<>/dev/tcp/127.0.0.1/$((p + 2))) 2>/dev/null && ! (exec 3<>/dev/tcp/127.0.0.1/$((p + 5))) 2>/dev/null; then
      echo "$p"; return
    fi
  done
  echo 25555
}
pb=$(free_base)
export COMPOSE_PROJECT_NAME=freefloat-e2e
export FREEFLOAT_IMAGE=$image BASE_IMAGE=$base TRAIN_CONFIG=./config/smoke.yaml RUN_NAME=e2e
export ACTORS=3 ENVS_PER_ACTOR=2 ACTOR_BATCH=128 PUBLISH_EVERY=50
export LEARNER_PUBLISH=127.0.0.1 LEARNER_PORTS="$pb-$((pb + 2))" METRICS_PORT=$((pb + 5))
dc() { docker-compose -f "$repo/deploy/docker-compose.yml" "$@"; }
dc config -q || fail "docker-compose config"
dc down -v --remove-orphans >/dev/null 2>&1 || true
compose_up=1
dc up -d --no-build --scale actor=3 learner actor evaluator || fail "docker-compose up"
phase "compose up"

learner_exec() { dc exec -T learner "$@"; }
# CURVE on every socket: the learner's own pair from the keygen service's volume.
curve=(--curve-client-key /keys/learner.secret --curve-server-key /keys/learner.public)
status() { learner_exec freefloat status --learner 127.0.0.1:5555 "${curve[@]}" 2>&1; }
metrics() {  # the learner's /metrics through the published port (bash only, no curl needed)
  local out
  out=$( (exec 3<>"/dev/tcp/127.0.0.1/$METRICS_PORT" && printf 'GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n' >&3 && cat <&3) 2>/dev/null) || true
  printf '%s\n' "$out"
}
# Actors whose transitions counter is > 0 in /metrics.
actors_with_data() {
  metrics | awk '/^freefloat_learner_actor_transitions(_total)?\{actor="[0-9]+"\}/ { if ($2 + 0 > 0) n++ } END { print n + 0 }'
}
# A sample by name, with or without the counter suffix _total.
metric() { metrics | awk -v m="$1" '$1 == m || $1 == m "_total" { print $2; exit }'; }
wait_for() {  # wait_for DESCRIPTION COMMAND...
  local what="$1"; shift
  local deadline=$(( $(date +%s) + timeout ))
  until "$@"; do
    [ "$(date +%s)" -lt "$deadline" ] || fail "timed out after $timeout s waiting for: $what"
    sleep 2
  done
  echo "e2e-docker: ok: $what"
}

three_actors_in_metrics() { [ "$(actors_with_data)" -ge 3 ]; }
three_actors_in_status() {
  # Rows of the actor table: "<id>  <last seen>  <transitions>  <lost>" with transitions > 0.
  [ "$(status | awk 'f && NF == 4 && $3 + 0 > 0 { n++ } /^actor +last seen/ { f = 1 } END { print n + 0 }')" -ge 3 ]
}
snapshot_written() { learner_exec sh -c 'ls /runs/e2e/snapshots/policy-*.pb' >/dev/null 2>&1; }
snapshot_evaluated() { learner_exec sh -c 'ls /runs/e2e/eval/policy-*.json' >/dev/null 2>&1; }

wait_for "transitions from 3 actors in the learner's /metrics" three_actors_in_metrics
wait_for "3 actors with transitions in freefloat status" three_actors_in_status
wait_for "a snapshot in /runs/e2e/snapshots" snapshot_written
wait_for "an evaluation in /runs/e2e/eval (evaluator)" snapshot_evaluated
status
learner_exec sh -c 'ls -l /runs/e2e /runs/e2e/snapshots /runs/e2e/eval'
# Pull the newest snapshot out of the running cluster and verify it.
learner_exec freefloat pull --learner 127.0.0.1:5555 "${curve[@]}" --out /tmp/pulled.pb || fail "freefloat pull"
docker cp "$(dc ps -q learner):/tmp/pulled.pb" "$work/pulled.pb" || fail "docker cp of the pulled snapshot"
# The image's user (uid 10001) reads it through the bind mount.
chmod 0755 "$work" && chmod 0644 "$work/pulled.pb"
docker run --rm -v "$work:/w:ro" "$image" freefloat policy-info --policy /w/pulled.pb || fail "policy-info on the pulled snapshot"
phase "fleet checks"

# --- 4. kill an actor, the learner carries on ----------------------------------
# Not `| head -n1`: under pipefail, head exiting first kills the pipeline with SIGPIPE (141).
actor_ids=$(dc ps -q actor)
victim=${actor_ids%%$'\n'*}
[ -n "$victim" ] || fail "no actor container"
steps_before=$(metric freefloat_learner_env_steps)
docker kill "$victim" >/dev/null || fail "docker kill $victim"
echo "e2e-docker: killed actor container ${victim:0:12} at env_steps $steps_before"
learner_carries_on() {
  local s u
  s=$(metric freefloat_learner_env_steps); u=$(metric freefloat_learner_updates)
  [ -n "$s" ] && [ -n "$u" ] && awk -v a="$s" -v b="$steps_before" 'BEGIN { exit !(a > b + 500) }'
}
wait_for "the learner's env steps grow after the kill" learner_carries_on
[ "$(docker inspect -f '{{.State.Running}}' "$(dc ps -q learner)")" = true ] || fail "the learner container stopped"
status
phase "actor killed, learner carries on"

# --- 5. tear down --------------------------------------------------------------
if [ "$keep" = 1 ]; then
  echo "e2e-docker: --keep: the fleet runs on (project $COMPOSE_PROJECT_NAME)"
else
  dc stop -t 60 learner >/dev/null || fail "stopping the learner"
  dc down -v --remove-orphans || fail "docker-compose down"
  compose_up=""
  [ -z "$(docker ps -aq --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME")" ] || fail "containers left after down"
fi
phase "tear down"

echo "e2e-docker: PASSED in $(( $(date +%s) - t0 )) s"
for t in "${timings[@]}"; do echo "  $t"; done
