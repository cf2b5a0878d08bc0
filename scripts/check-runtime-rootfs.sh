#!/usr/bin/env bash
# Checks, without a Docker engine, that the runtime stage of docker/Dockerfile
# names every package the `freefloat` binary needs: debootstraps a bare
# bookworm minbase (what docker/build-base-image.sh imports), installs only
# the packages listed between the `runtime-packages-begin/end` markers of the
# Dockerfile, copies the binary in, and under chroot runs `freefloat --version`,
# `ldd` (no "not found") and a tiny rollout (spec §7) as an unprivileged user.
#
# Usage: scripts/check-runtime-rootfs.sh [--binary PATH] [--rootfs DIR] [--mirror URL]
#   --binary  the freefloat binary (default: build/app/freefloat)
#   --rootfs  reuse this debootstrapped tree (it is copied, not changed);
#             default: debootstrap a new one into a temporary directory
#   --mirror  Debian mirror (default: the one apt uses, as build-base-image.sh)
# Needs root (debootstrap, chroot). Exit: 0 sufficient, 1 not, 2 usage/setup.
# Prints the seconds it took.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

binary="$repo/build/app/freefloat"
rootfs_in=""
mirror=""
while [ $# -gt 0 ]; do
  case "$1" in
    --binary) binary="$2"; shift 2 ;;
    --rootfs) rootfs_in="$2"; shift 2 ;;
    --mirror) mirror="$2"; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "check-runtime-rootfs: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ "$(id -u)" -eq 0 ] || { echo "check-runtime-rootfs: needs root (debootstrap, chroot)" >&2; exit 2; }
[ -x "$binary" ] || { echo "check-runtime-rootfs: no binary at $binary (build it, or pass --binary)" >&2; exit 2; }
command -v debootstrap >/dev/null || { echo "check-runtime-rootfs: apt-get install debootstrap" >&2; exit 2; }

# The package list exactly as the Dockerfile's runtime stage installs it.
packages=$(sed -n '/# runtime-packages-begin/,/# runtime-packages-end/p' docker/Dockerfile \
  | sed -n '/apt-get install/,/&&/p' | tr ' \\' '\n\n' \
  | grep -E '^[a-z0-9][a-z0-9.+-]+$' | grep -vE '^(apt-get|install|rm|update)$' | sort -u | tr '\n' ' ')
[ -n "$packages" ] || { echo "check-runtime-rootfs: no package list between the markers of docker/Dockerfile" >&2; exit 2; }
echo "check-runtime-rootfs: runtime packages:" $packages

if [ -z "$mirror" ]; then
  mirror=$(grep -hEo 'https?://[^[:space:]]+/debian/?([[:space:]]|$)' /etc/apt/sources.list /etc/apt/sources.list.d/*.sources \
    /etc/apt/sources.list.d/*.list 2>/dev/null | head -n1 | tr -d '[:space:]' || true)
  [ -n "$mirror" ] || mirror=http://deb.debian.org/debian
fi

start=$(date +%s)
root=$(mktemp -d /tmp/freefloat-rootfs.XXXXXX)
chmod 0755 "$root"  # the tree's / : mktemp's 0700 would lock the unprivileged user out
cleanup() {
  for m in proc dev; do umount "$root/$m" 2>/dev/null || true; done
  rm -rf --one-file-system "$root"
}
trap cleanup EXIT

if [ -n "$rootfs_in" ]; then
  cp -a "$rootfs_in/." "$root/"
else
  debootstrap --variant=minbase bookworm "$root" "$mirror" >"$root.debootstrap.log" 2>&1 \
    || { tail -n 20 "$root.debootstrap.log" >&2; exit 2; }
  rm -f "$root.debootstrap.log"
fi
t_rootfs=$(( $(date +%s) - start ))

cp /etc/resolv.conf "$root/etc/resolv.conf"
printf 'deb %s bookworm main\n' "$mirror" >"$root/etc/apt/sources.list"
echo 'Acquire::Check-Valid-Until "false";' >"$root/etc/apt/apt.conf.d/99freefloat-snapshot"
mount -t proc proc "$root/proc"
mount --bind /dev "$root/dev"
# shellcheck disable=SC2086  # word splitting of the package list is intended
chroot "$root" sh -c "apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $packages >/dev/null" \
  || { echo "check-runtime-rootfs: installing the runtime packages failed" >&2; exit 1; }
install -m 0755 "$binary" "$root/usr/local/bin/freefloat"
chroot "$root" sh -c 'id freefloat >/dev/null 2>&1 || useradd --system --uid 10001 --create-home freefloat'

fail=0
if chroot "$root" ldd /usr/local/bin/freefloat | grep 'not found'; then
  echo "check-runtime-rootfs: the libraries above are missing: add their packages to docker/Dockerfile" >&2
  fail=1
fi
chroot "$root" su -s /bin/sh freefloat -c 'freefloat --version' || fail=1
# A 0.1 s open-loop rollout of ffsm6 (spec §7): physics, YAML models, CSV out.
{
  echo "t,u1,u2,u3,u4,u5,u6"
  for i in 0 1 2 3 4 5 6 7 8 9; do echo "0.0$i,0.5,0,0,0,0,0"; done
} >"$root/tmp/torques.csv"
chmod 0644 "$root/tmp/torques.csv"
if chroot "$root" su -s /bin/sh freefloat -c \
  'freefloat rollout --model ffsm6 --torques /tmp/torques.csv --out /tmp/out.csv --dt 0.01'; then
  rows=$(wc -l <"$root/tmp/out.csv")
  [ "$rows" -eq 12 ] || { echo "check-runtime-rootfs: rollout wrote $rows lines, expected 12" >&2; fail=1; }
else
  fail=1
fi
echo "check-runtime-rootfs: rootfs $t_rootfs s, total $(( $(date +%s) - start )) s"
[ "$fail" = 0 ] && echo "check-runtime-rootfs: PASSED: the runtime packages are sufficient" \
  || echo "check-runtime-rootfs: FAILED" >&2
exit "$fail"
