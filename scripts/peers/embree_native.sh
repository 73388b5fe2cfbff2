#!/usr/bin/env bash
# Native Embree 3 peer (scripts/peers/embree_native.c): compiles the driver and runs it.
# Usage: scripts/peers/embree_native.sh MESH.ply RAYS1.bin [RAYS2.bin ...]
#   (inputs from `scripts/peers/embree_rays.py --write-dir D`: D/sphere.ply D/rays_*.bin)
# Needs gcc and Debian's libembree-dev (Embree 3). The binary goes to $DISTRAY_PEERS_BIN if set
# (kept there), else to a temporary directory removed on exit. Exit 3: not installed.
set -euo pipefail
src="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/embree_native.c"

if ! command -v gcc >/dev/null 2>&1 || [[ ! -f /usr/include/embree3/rtcore.h ]]; then
  echo "embree-native: not installed (apt-get install libembree-dev)" >&2
  exit 3
fi

if [[ -n "${DISTRAY_PEERS_BIN:-}" ]]; then
  dir="$DISTRAY_PEERS_BIN"
  mkdir -p "$dir"
else
  dir="$(mktemp -d)"
  trap 'rm -rf "$dir"' EXIT
fi
bin="$dir/embree_native"
gcc -O2 -std=c99 -Wall -Wextra -o "$bin" "$src" -lembree3
"$bin" "$@"
