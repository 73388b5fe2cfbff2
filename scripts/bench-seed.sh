#!/usr/bin/env bash
# The seven seed scenes of the original system at their default settings (1024x768, Whitted,
# 6x6 samples per pixel), timed on this machine beside the original's single-machine times
# (a 2.4 GHz Pentium 4, from its write-up), and the README's thumbnails.
#
# 1. Render times: each scene rendered once with all cores (`distray render`, local
#    transport), wall time from the render itself (load time apart) and peak RSS; a table
#    with the original's seconds and the speed-up. Images go to target/bench-seed/.
# 2. --thumbnails: docs/img/<name>.png, 256x192 renders at the default samples (each well
#    under 200 kB).
# 3. --memory: ply with one instance of each mesh against all instances (4 knots of
#    204,800 triangles, 2 bunnies): peak RSS of `distray info` (load and build) and of a
#    64x48 render, to show that instancing does not copy meshes.
#
# 4. --baseline BIN: each scene rendered by BIN (an earlier build of distray) and by this
#    build, interleaved, in one run; a table of both times and the speed-up, in
#    target/bench-seed/versus.csv. The images are compared (`distray diff`).
#
# Usage: scripts/bench-seed.sh [--scenes "ply cube_area"] [--size WxH] [--spp N]
#                              [--thumbnails] [--memory] [--no-times] [--baseline BIN]
# Output: target/bench-seed/times.csv (scene,seconds,load_seconds,peak_rss_kb,rays,
#         nan_samples,original_seconds) and memory.csv.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

SCENES="dist_texture_test cube_reflect ply cube_area bump_sphere plexi_bump area_sphere"
EXTRA=()
THUMBS=0
MEMORY=0
TIMES=1
BASELINE=
while [ $# -gt 0 ]; do
  case "$1" in
    --scenes) SCENES=$2; shift ;;
    --size) EXTRA+=(--size "$2"); shift ;;
    --spp) EXTRA+=(--spp "$2"); shift ;;
    --thumbnails) THUMBS=1 ;;
    --memory) MEMORY=1 ;;
    --no-times) TIMES=0 ;;
    --baseline) BASELINE=$2; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

declare -A ORIGINAL=(
  [dist_texture_test]=706 [cube_reflect]=558 [ply]=1076 [cube_area]=14029
  [bump_sphere]=9521 [plexi_bump]=39092 [area_sphere]=excessive
)

# shellcheck source=scripts/bench-lib.sh
. scripts/bench-lib.sh
bench_build target/bench-seed

if [ "$TIMES" = 1 ]; then
  echo "scene,seconds,load_seconds,peak_rss_kb,rays,nan_samples,original_seconds" >"$OUT/times.csv"
  printf '%-18s %10s %10s %10s %12s\n' scene distray_s peak_MiB original_s speed-up
  for s in $SCENES; do
    /usr/bin/time -f "%M" -o "$OUT/$s.rss" \
      "$BIN" render "scenes/$s.toml" "${EXTRA[@]}" -o "$OUT/$s.png" --stats "$OUT/$s.json" --quiet
    secs=$(json_field "$OUT/$s.json" seconds)
    load=$(json_field "$OUT/$s.json" load_seconds)
    rays=$(json_field "$OUT/$s.json" rays)
    nan=$(json_field "$OUT/$s.json" nan_samples)
    rss=$(tail -1 "$OUT/$s.rss")
    orig=${ORIGINAL[$s]}
    echo "$s,$secs,$load,$rss,$rays,$nan,$orig" >>"$OUT/times.csv"
    speedup=$(python3 -c "import sys; o=sys.argv[1]; print('%.0fx' % (float(o)/float(sys.argv[2])) if o.isdigit() else '-')" "$orig" "$secs")
    printf '%-18s %10.1f %10.1f %10s %12s\n' "$s" "$secs" "$(python3 -c "print($rss/1024)")" "$orig" "$speedup"
  done
fi

if [ -n "$BASELINE" ]; then
  echo "scene,baseline_seconds,seconds,speedup" >"$OUT/versus.csv"
  printf '%-18s %12s %10s %9s\n' scene baseline_s distray_s speed-up
  for s in $SCENES; do
    "$BASELINE" render "scenes/$s.toml" "${EXTRA[@]}" -o "$OUT/$s.base.exr" --stats "$OUT/$s.base.json" --quiet
    "$BIN" render "scenes/$s.toml" "${EXTRA[@]}" -o "$OUT/$s.new.exr" --stats "$OUT/$s.new.json" --quiet
    b=$(json_field "$OUT/$s.base.json" seconds)
    n=$(json_field "$OUT/$s.new.json" seconds)
    r=$(python3 -c "import sys; print('%.2f' % (float(sys.argv[1])/float(sys.argv[2])))" "$b" "$n")
    echo "$s,$b,$n,$r" >>"$OUT/versus.csv"
    printf '%-18s %12.2f %10.2f %8sx   %s\n' "$s" "$b" "$n" "$r" \
      "$("$BIN" diff "$OUT/$s.base.exr" "$OUT/$s.new.exr" 2>&1 | head -n 1)"
  done
fi

if [ "$THUMBS" = 1 ]; then
  mkdir -p docs/img
  for s in $SCENES; do
    "$BIN" render "scenes/$s.toml" --size 256x192 -o "docs/img/$s.png" --quiet
    echo "docs/img/$s.png: $(stat -c %s "docs/img/$s.png") bytes"
  done
fi

if [ "$MEMORY" = 1 ]; then
  # One instance of each mesh: the ply scene without knots 2-4 and bunny 2, written beside it
  # so that its asset paths resolve, and removed on exit.
  ONE=scenes/.ply-one-instance.toml
  trap 'rm -f "$ONE"' EXIT
  python3 - "$ONE" <<'PY'
import re, sys
text = open("scenes/ply.toml").read()
head, *blocks = re.split(r"(?m)^(?=\[\[objects\]\])", text)
keep = [b for b in blocks if not re.search(r'name = "(knot [234]|bunny 2)"', b)]
open(sys.argv[1], "w").write(head + "".join(keep))
PY
  echo "variant,instances,triangles_rendered,info_peak_rss_kb,render_peak_rss_kb" >"$OUT/memory.csv"
  for variant in one all; do
    scene=$ONE
    [ "$variant" = all ] && scene=scenes/ply.toml
    /usr/bin/time -f "%M" -o "$OUT/info.rss" "$BIN" info "$scene" --json >"$OUT/info-$variant.json"
    /usr/bin/time -f "%M" -o "$OUT/render.rss" "$BIN" render "$scene" --size 64x48 --spp 1 -o "$OUT/mem-$variant.png" --quiet
    inst=$(json_field "$OUT/info-$variant.json" instances)
    tris=$(json_field "$OUT/info-$variant.json" instanced_triangles)
    echo "$variant,$inst,$tris,$(tail -1 "$OUT/info.rss"),$(tail -1 "$OUT/render.rss")" >>"$OUT/memory.csv"
  done
  column -s, -t "$OUT/memory.csv"
fi
