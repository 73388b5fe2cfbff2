#!/usr/bin/env bash
# Benchmarks distray side by side with its peers, in one run, and prints ratios.
#
# 1. Cornell box, 256x256, 256 spp, path tracing, max_depth 8, 2 threads: distray's
#    M camera samples/s, then Mitsuba 3's llvm_ad_rgb on the same scene and settings
#    (scripts/peers/mitsuba_cornell.py), and the ratio distray/Mitsuba.
# 2. Ray traversal on a 1,048,576-triangle UV sphere (scripts/peers/embree_rays.py writes the
#    mesh and 1M coherent + 1M incoherent rays): distray's BVH build time and single-thread
#    rays/s (`distray bench-rays`), then Embree 4 through embreex and native Embree 3
#    (Debian's libembree-dev, scripts/peers/embree_native.c, rtcIntersect1 on one thread) on the
#    same rays, and ratios against each.
# 3. --baseline BIN: the same Cornell render and rays with BIN (an earlier distray build) in the
#    same run, and this build's speed-up over it.
# distray's figures are at the instruction-set level DISTRAY_ISA picks (default: the best).
#
# The peers run when their Python venv exists (default /tmp/peers, see ../shared/PEERS.md or
# run with --install-peers to create it). Without them only distray's figures are printed.
#
# Usage: scripts/bench.sh [--install-peers] [--spp N] [--rays N] [--baseline BIN]
# Env:   DISTRAY_PEERS=/path/to/venv   (default /tmp/peers)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

PEERS=${DISTRAY_PEERS:-/tmp/peers}
SPP=256
RAYS=1000000
INSTALL=0
BASELINE=
while [ $# -gt 0 ]; do
  case "$1" in
    --install-peers) INSTALL=1 ;;
    --spp) SPP=$2; shift ;;
    --rays) RAYS=$2; shift ;;
    --baseline) BASELINE=$2; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

if [ "$INSTALL" = 1 ] && [ ! -x "$PEERS/bin/python" ]; then
  python3 -m venv "$PEERS"
  "$PEERS/bin/pip" install -q mitsuba==3.9.1 numpy embreex
  apt-get update -qq && apt-get install -y -qq libllvm19 libembree-dev >/dev/null
fi
export DRJIT_LIBLLVM_PATH=${DRJIT_LIBLLVM_PATH:-/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1}

# shellcheck source=scripts/bench-lib.sh
. scripts/bench-lib.sh
bench_build
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
field() { python3 -c "import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])" "$@"; }

echo "== Cornell box 256x256, $SPP spp, path, max_depth 8, 2 threads (load: $(cut -d' ' -f1-3 /proc/loadavg))"
$BIN render scenes/cornell.toml -o "$WORK/distray.exr" --spp "$SPP" --threads 2 --max-depth 8 \
  --integrator path --quiet --stats "$WORK/stats.json"
D=$(json_field "$WORK/stats.json" samples_per_second)
printf 'distray (%s):      %8.3f M samples/s\n' "$(json_field "$WORK/stats.json" isa)" "$(python3 -c "print($D/1e6)")"
if [ -n "$BASELINE" ]; then
  "$BASELINE" render scenes/cornell.toml -o "$WORK/baseline.exr" --spp "$SPP" --threads 2 --max-depth 8 \
    --integrator path --quiet --stats "$WORK/baseline.json"
  B=$(json_field "$WORK/baseline.json" samples_per_second)
  printf 'baseline:            %8.3f M samples/s   distray/baseline = %.2f\n' \
    "$(python3 -c "print($B/1e6)")" "$(python3 -c "print($D/$B)")"
fi
if [ -x "$PEERS/bin/python" ]; then
  for variant in llvm_ad_rgb scalar_rgb; do
    M=$("$PEERS/bin/python" scripts/peers/mitsuba_cornell.py --variant $variant --spp "$SPP" \
        --seed 0 --threads 2 -o "$WORK/mitsuba_$variant.exr" 2>/dev/null | tail -n 1)
    MS=$(field "$M" samples_per_second)
    printf 'mitsuba %-12s %8.3f M samples/s   distray/mitsuba = %.2f\n' "$variant" \
      "$(python3 -c "print($MS/1e6)")" "$(python3 -c "print($D/$MS)")"
  done
  $BIN diff "$WORK/distray.exr" "$WORK/mitsuba_llvm_ad_rgb.exr" | sed 's/^/  distray vs mitsuba llvm_ad_rgb: /'
else
  echo "mitsuba: not installed ($PEERS); run with --install-peers"
fi

echo
echo "== 1,048,576-triangle sphere, $RAYS rays per kind, one thread"
if [ -x "$PEERS/bin/python" ]; then
  "$PEERS/bin/python" scripts/peers/embree_rays.py --rays "$RAYS" --write-dir "$WORK" > "$WORK/embree.jsonl"
  RAYFILES=("$WORK/sphere.ply" "$WORK/rays_coherent.bin" "$WORK/rays_incoherent.bin")
  OUT=$($BIN bench-rays "${RAYFILES[@]}")
  echo "$OUT"
  cat "$WORK/embree.jsonl"
  scripts/peers/embree_native.sh "${RAYFILES[@]}" >"$WORK/native.jsonl" 2>/dev/null || true
  cat "$WORK/native.jsonl"
  BOUT=
  [ -n "$BASELINE" ] && BOUT=$("$BASELINE" bench-rays "${RAYFILES[@]}")
  python3 - "$WORK/embree.jsonl" "$WORK/native.jsonl" <<PY
import json, sys
d = {}
for who, text in (("distray", """$OUT"""), ("baseline", """$BOUT""")):
    for line in text.splitlines():
        r = json.loads(line); d[(who, r["kind"].replace("rays_", ""))] = r
for who, path in (("embree", sys.argv[1]), ("embree-native", sys.argv[2])):
    for line in open(path):
        r = json.loads(line); d[(who, r["kind"])] = r
b = d[("distray", "build")]["build_seconds"]
for peer in ("embree", "embree-native", "baseline"):
    key = (peer, "build") if peer == "baseline" else (peer, "coherent")
    if key not in d:
        continue
    eb = d[key]["build_seconds"]
    print(f"BVH build: distray {b:.3f} s, {peer} {eb:.3f} s, distray/{peer} time = {b/eb:.2f}")
    for k in ("coherent", "incoherent"):
        a, e = d[("distray", k)], d[(peer, k)]
        print(f"  {k:10s}: distray {a['rays_per_second']/1e6:.3f} M rays/s, {peer} {e['rays_per_second']/1e6:.3f} M rays/s, "
              f"ratio {a['rays_per_second']/e['rays_per_second']:.2f}; hits {a['hits']} vs {e['hits']}")
PY
else
  echo "embree: not installed ($PEERS); run with --install-peers"
fi
