#!/usr/bin/env bash
# Deploys deploy/docker-compose.yml as a Docker Swarm stack (docs/deployment.md
# "Docker Swarm"). `docker stack deploy` refuses compose `profiles:` and does
# not read .env, so this renders the file with docker-compose first (knobs
# from deploy/.env or the environment, as for compose), keeps the services of
# no profile plus those of the profiles asked for, drops the keys swarm does
# not take (profiles, build, depends_on conditions), gives the learner DNS
# round-robin discovery with its ports published on its node, and deploys it.
#
# Usage: deploy/stack-deploy.sh [--profile NAME]... [--curve-secrets] [--print] STACK
#   --profile NAME   also deploy the services of profile NAME (hil, monitoring)
#   --curve-secrets  the CURVE keys as swarm secrets from this host's files
#                    (docker-compose.curve.yml; needed on several nodes, where
#                    the keygen service's node-local volume reaches one node)
#   --print          print the rendered stack file instead of deploying it
# Needs docker-compose (v1, a Python program: its python3 and PyYAML render)
# and, to deploy, a swarm manager (docker swarm init).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

profiles=() print=0 secrets=0 stack=""
while [ $# -gt 0 ]; do
  case "$1" in
    --profile) profiles+=("$2"); shift 2 ;;
    --print) print=1; shift ;;
    --curve-secrets) secrets=1; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    -*) echo "stack-deploy: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) [ -z "$stack" ] || { echo "stack-deploy: one STACK name only" >&2; exit 2; }; stack="$1"; shift ;;
  esac
done
[ -n "$stack" ] || [ "$print" = 1 ] || { echo "stack-deploy: give the STACK name (see --help)" >&2; exit 2; }

env_args=()
[ -f "$here/.env" ] && env_args=(--env-file "$here/.env")
files=(-f "$here/docker-compose.yml")
[ "$secrets" = 1 ] && files+=(-f "$here/docker-compose.curve.yml")
rendered=$(docker-compose "${files[@]}" "${env_args[@]}" config)

python=/usr/bin/python3
[ -x "$python" ] || python=python3
stackfile=$(FREEFLOAT_PROFILES="${profiles[*]:-}" FREEFLOAT_CURVE_SECRETS="$secrets" "$python" -c '
import os, sys, yaml
doc = yaml.safe_load(sys.stdin)
wanted = set(os.environ["FREEFLOAT_PROFILES"].split())
# With the keys as secrets, the keygen service and its node-local volume go:
# compose merges the override into the volume lists, it cannot remove them.
secrets = os.environ["FREEFLOAT_CURVE_SECRETS"] == "1"
services = {}
for name, s in doc["services"].items():
    p = s.pop("profiles", None)
    if p and not wanted.intersection(p):
        continue
    if secrets and name == "keygen":
        continue
    if secrets and "volumes" in s:
        s["volumes"] = [v for v in s["volumes"] if str(v).split(":")[1:2] != ["/keys"]]
        if not s["volumes"]:
            del s["volumes"]
    s.pop("build", None)
    # Swarm takes depends_on as a list (and ignores it); compose renders conditions.
    if isinstance(s.get("depends_on"), dict):
        s["depends_on"] = sorted(s["depends_on"])
    services[name] = s
for s in services.values():
    if "depends_on" in s:
        s["depends_on"] = [d for d in s["depends_on"] if d in services]
        if not s["depends_on"]:
            del s["depends_on"]
# The learner by DNS round robin: `learner` resolves to its task address, not
# to a virtual IP (IPVS), so the long-lived ZeroMQ connections go
# straight to it and no IPVS idle timeout cuts them. dnsrr cannot publish
# through the routing mesh: its ports are published on the learner node itself.
learner = services.get("learner")
if learner is not None:
    learner.setdefault("deploy", {})["endpoint_mode"] = "dnsrr"
    ports = []
    for p in learner.get("ports", []):
        spec, _, proto = str(p).partition("/")
        parts = spec.split(":")
        ports.append({"target": int(parts[-1]), "published": int(parts[-2]),
                      "protocol": proto or "tcp", "mode": "host"})
    if ports:
        learner["ports"] = ports
doc["services"] = services
if secrets:
    doc.get("volumes", {}).pop("keys", None)
    if not doc.get("volumes"):
        doc.pop("volumes", None)
    # Only the secrets a deployed service reads: swarm creates every one listed.
    used = {x["source"] for s in services.values() for x in s.get("secrets", [])}
    doc["secrets"] = {k: v for k, v in doc.get("secrets", {}).items() if k in used}
doc["version"] = "3.9"
yaml.safe_dump(doc, sys.stdout, default_flow_style=False, sort_keys=False)
' <<<"$rendered")

if [ "$print" = 1 ]; then
  printf '%s\n' "$stackfile"
  exit 0
fi
printf '%s\n' "$stackfile" | docker stack deploy -c - "$stack"
