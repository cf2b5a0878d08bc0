#!/usr/bin/env bash
# Builds a local Debian 12 (bookworm) base image from Debian's own packages,
# for machines that reach a Debian mirror but no container registry:
#
#   debootstrap --variant=minbase bookworm ROOTFS MIRROR  ->  tar  ->  docker import
#
# The result (default tag freefloat/bookworm-base:latest) replaces
# debian:bookworm-slim in the project image:
#
#   bash docker/build-base-image.sh
#   docker build -f docker/Dockerfile \
#     --build-arg BASE_IMAGE=freefloat/bookworm-base:latest -t freefloat:latest .
#
# Usage: build-base-image.sh [--tag TAG] [--mirror URL] [--rootfs DIR] [--keep-rootfs]
#   --tag     image tag to create (default freefloat/bookworm-base:latest)
#   --mirror  Debian mirror (default: the first deb.debian.org-style URI apt
#             uses on this machine, else http://deb.debian.org/debian)
#   --rootfs  where to debootstrap (default: a temporary directory, removed)
# Needs root (debootstrap chroots), debootstrap and a Docker engine (docker
# import). Prints the image id and the elapsed seconds at the end.
set -euo pipefail

tag="freefloat/bookworm-base:latest"
mirror=""
rootfs=""
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --tag) tag="$2"; shift 2 ;;
    --mirror) mirror="$2"; shift 2 ;;
    --rootfs) rootfs="$2"; shift 2 ;;
    --keep-rootfs) keep=1; shift ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    *) echo "build-base-image: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

if [ "$(id -u)" -ne 0 ]; then
  echo "build-base-image: needs root (debootstrap chroots into the new tree); run with sudo" >&2
  exit 2
fi
for tool in debootstrap docker tar; do
  command -v "$tool" >/dev/null || { echo "build-base-image: '$tool' not found (apt-get install debootstrap docker.io)" >&2; exit 2; }
done
if ! docker info >/dev/null 2>&1; then
  echo "build-base-image: no Docker engine answers (DOCKER_HOST=${DOCKER_HOST:-unset}); start dockerd first" >&2
  exit 2
fi

# The mirror apt already uses is the one this machine can reach.
mirror_from_apt() {
  local f uri
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
    [ -r "$f" ] || continue
    uri=$(grep -Eo '(URIs:[[:space:]]*|^deb[[:space:]]+)(\[[^]]*\][[:space:]]+)?https?://[^[:space:]]+/debian/?([[:space:]]|$)' "$f" \
      | grep -Eo 'https?://[^[:space:]]+' | head -n1 || true)
    if [ -n "$uri" ]; then echo "$uri"; return; fi
  done
  echo "http://deb.debian.org/debian"
}
[ -n "$mirror" ] || mirror=$(mirror_from_apt)

start=$(date +%s)
cleanup_rootfs=0
if [ -z "$rootfs" ]; then
  rootfs=$(mktemp -d /tmp/freefloat-bookworm.XXXXXX)
  cleanup_rootfs=1
fi
cleanup() {
  if [ "$cleanup_rootfs" = 1 ] && [ "$keep" = 0 ]; then rm -rf --one-file-system "$rootfs"; fi
}
trap cleanup EXIT

echo "build-base-image: debootstrap bookworm (minbase) from $mirror into $rootfs"
debootstrap --variant=minbase bookworm "$rootfs" "$mirror"

# Same sources as the mirror we used, so apt-get inside the image works, and
# the image is small: no apt lists or caches, no docs.
cat > "$rootfs/etc/apt/sources.list" <<SRC
deb $mirror bookworm main
deb $mirror bookworm-updates main
SRC
rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin "$rootfs"/var/cache/apt/archives/*.deb
# Mirrors that serve a snapshot have old Release dates; apt must not refuse them.
cat > "$rootfs/etc/apt/apt.conf.d/99freefloat-snapshot" <<'APT'
Acquire::Check-Valid-Until "false";
APT

echo "build-base-image: docker import -> $tag"
id=$(tar --numeric-owner -C "$rootfs" -c . | docker import \
  --change 'CMD ["/bin/bash"]' \
  --change 'ENV LANG=C.UTF-8' \
  --message "debootstrap --variant=minbase bookworm $mirror" - "$tag")
echo "build-base-image: $tag $id ($(( $(date +%s) - start )) s)"
