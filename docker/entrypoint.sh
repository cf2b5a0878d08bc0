#!/bin/sh
# Entrypoint of the freefloat image: runs its arguments (a `freefloat ...`
# command line, docs/deployment.md), with one addition for scaled actors.
#
# Every actor needs a distinct --id (its seed stream is derive_seed(run seed,
# id), and the learner counts transitions per id), but replicas of one compose
# service, swarm service or k8s Deployment share one command line. So when the
# command is `freefloat actor` without --id, this appends `--id N`:
#   - N = $FREEFLOAT_ACTOR_ID when it is a number (swarm sets it per replica
#     from {{.Task.Slot}}; set it yourself for a fixed, reproducible id);
#   - otherwise N = the last two bytes of the container's IPv4 address
#     (3rd octet * 256 + 4th), unique among the containers of one network of
#     up to /16 (compose networks, k8s pod ranges), though not stable across a
#     restart that changes the address.
# Prints the chosen id on stderr so `docker logs` shows it.
set -eu

if [ "$#" -ge 2 ] && [ "$1" = freefloat ] && [ "$2" = actor ]; then
  has_id=0
  for a in "$@"; do
    case "$a" in --id|--id=*) has_id=1 ;; esac
  done
  if [ "$has_id" = 0 ]; then
    id="${FREEFLOAT_ACTOR_ID:-}"
    case "$id" in
      ''|*[!0-9]*)
        host=$(cat /proc/sys/kernel/hostname)
        ip=$(getent ahostsv4 "$host" | awk 'NR == 1 { print $1 }')
        case "$ip" in
          *.*.*.*)
            id=$(echo "$ip" | awk -F. '{ print $3 * 256 + $4 }') ;;
          *)
            echo "freefloat-entrypoint: no IPv4 address for host '$host' and FREEFLOAT_ACTOR_ID is" \
              "'${FREEFLOAT_ACTOR_ID:-}' (not a number): set FREEFLOAT_ACTOR_ID or pass --id" >&2
            exit 2 ;;
        esac ;;
    esac
    echo "freefloat-entrypoint: actor id $id" >&2
    set -- "$@" --id "$id"
  fi
fi
exec "$@"
