#!/usr/bin/env bash
# The README's glTF thumbnails: every glTF file of tests/data/models/gltf/ and
# scenes/cornell.gltf rendered as `distray render FILE` renders it (its own camera or the
# framing one, its lights or the white sky), at 160x120 and 64 spp, to docs/img/gltf/NAME.png,
# and each file's load warnings to docs/img/gltf/NAME.txt.
#
# Usage: scripts/gltf-thumbnails.sh [--spp N]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SPP=64
[ "${1:-}" = --spp ] && SPP=$2
# shellcheck source=scripts/bench-lib.sh
. scripts/bench-lib.sh
bench_build
mkdir -p docs/img/gltf
for f in tests/data/models/gltf/*.gltf tests/data/models/gltf/*.glb scenes/cornell.gltf; do
  name=$(basename "${f%.*}")
  "$BIN" render "$f" -o "docs/img/gltf/$name.png" --size 160x120 --spp "$SPP" --quiet \
    2> "docs/img/gltf/$name.txt"
  sed -i "s|^distray: warning: $(dirname "$f")/||" "docs/img/gltf/$name.txt"
  echo "docs/img/gltf/$name.png"
done
