#!/usr/bin/env bash
# Regenerates the convergence studies of docs/accuracy.md: error against run time, one
# `distray converge` per study, CSVs and SVG plots in docs/accuracy/, and the fitted slopes
# in docs/accuracy/slopes.txt.
#
# 1. cornell-path: the Cornell box, path tracer, 128x128, 4..256 spp x 2 seeds, against its
#    own 4096-spp reference (another seed).
# 2. bump_sphere-whitted: a seed scene with the Whitted integrator, 64x48, 1, 4, 16, 64 spp
#    (square counts: full strata) x 2 seeds, against a 1024-spp reference.
# 3. cube_area-path: a seed scene with the path tracer, 64x48, 4..128 spp x 2 seeds, against
#    a 2048-spp reference.
# 4. cornell-depth2-{path,whitted}: both integrators on a scene where they estimate the same
#    image (the diffuse Cornell box at max_depth 2: direct light only), 64x64, against one
#    shared 8192-spp path-traced reference.
# 5. analytic-*: three scenes of scenes/analytic/ against their closed-form images.
# 6. estimate-*: the estimated relMSE against the true one at 64, 256 and 1024 spp, for the
#    Cornell box (path, 64x64) and bump_sphere, cube_reflect and cube_area (Whitted and path,
#    48x36; Whitted both in one pass and in progressive passes, as --target-error renders
#    it); docs/accuracy/estimate.csv and the table in estimate.md. Each sample count is
#    rendered with four seeds; the truth is half the relMSE between the images of each pair
#    (pair_rel_mse, normalised by a 4096-spp reference of another seed), which holds no
#    reference noise, averaged over the two pairs, and the estimate is the mean of the four
#    renders' own. The relMSE
#    against the reference, corrected by x 4096 / (4096 + spp) (the 1/n share of an
#    unbiased reference's noise), is listed beside it: for stratified renders, whose noise
#    falls faster than 1/n, that correction removes too much.
#    `--estimate-only` runs just this part.
#
# Usage: scripts/accuracy.sh        (about two minutes on 2 cores)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
# shellcheck source=scripts/bench-lib.sh
. scripts/bench-lib.sh
bench_build docs/accuracy

estimate_table() {
  echo "study,spp,est_rel_mse,pair_rel_mse,ratio,rel_mse_corrected,ratio_corrected" >"$OUT/estimate.csv"
  for spec in "cornell path 64x64 plain" \
    "bump_sphere whitted 48x36 progressive" "bump_sphere whitted 48x36 plain" \
    "bump_sphere path 48x36 plain" \
    "cube_reflect whitted 48x36 progressive" "cube_reflect whitted 48x36 plain" \
    "cube_reflect path 48x36 plain" \
    "cube_area whitted 48x36 progressive" "cube_area whitted 48x36 plain" \
    "cube_area path 48x36 plain"; do
    read -r scene integrator size mode <<<"$spec"
    flags=()
    [ "$mode" = progressive ] && flags=(--progressive)
    name=$scene-$integrator-$mode
    "$BIN" converge "scenes/$scene.toml" --integrator "$integrator" --size "$size" "${flags[@]}" \
      --reference-spp 4096 --spp 64,256,1024 --repeats 4 -o "$OUT/estimate-$name.csv" \
      2>"$OUT/estimate-$name.log"
    python3 - "$OUT/estimate-$name.csv" "$name" >>"$OUT/estimate.csv" <<'PY'
import csv, sys
rows = {}
for r in csv.DictReader(open(sys.argv[1])):
    rows.setdefault(int(r["spp"]), []).append(r)
mean = lambda xs: sum(xs) / len(xs)
for spp, rs in rows.items():
    est = mean([float(r["est_rel_mse"]) for r in rs])
    pair = mean([float(r["pair_rel_mse"]) for r in rs if r["pair_rel_mse"]])
    corr = mean([float(r["rel_mse"]) for r in rs]) * 4096 / (4096 + spp)
    print(f"{sys.argv[2]},{spp},{est:.4e},{pair:.4e},{est / pair:.3f},{corr:.4e},{est / corr:.3f}")
PY
    rm -f "$OUT/estimate-$name.csv" "$OUT/estimate-$name.log"
  done
  python3 - "$OUT/estimate.csv" >"$OUT/estimate.md" <<'PY'
import csv, sys
print("| render | spp | estimated relMSE | true relMSE (pair) | estimate / truth | against the reference, corrected | estimate / that |")
print("|---|---|---|---|---|---|---|")
for r in csv.DictReader(open(sys.argv[1])):
    print(f"| `{r['study']}` | {r['spp']} | {float(r['est_rel_mse']):.3g} | {float(r['pair_rel_mse']):.3g} | **{r['ratio']}** | {float(r['rel_mse_corrected']):.3g} | {r['ratio_corrected']} |")
PY
  cat "$OUT/estimate.md"
}
if [ "${1:-}" = --estimate-only ]; then
  estimate_table
  exit 0
fi
: >"$OUT/slopes.txt"

study() { # name, scene, then converge flags
  local name=$1 scene=$2
  shift 2
  "$BIN" converge "$scene" "$@" -o "$OUT/$name.csv" --plot "$OUT/$name.svg" 2>"$OUT/$name.log"
  echo "$name: $(grep -o 'slope of log relMSE against log seconds: [-0-9.]*' "$OUT/$name.log" | awk '{print $NF}')" |
    tee -a "$OUT/slopes.txt"
}

study cornell-path scenes/cornell.toml --size 128x128 --reference-spp 4096 \
  --spp 4,8,16,32,64,128,256 --repeats 2
study bump_sphere-whitted scenes/bump_sphere.toml --size 64x48 --reference-spp 1024 \
  --spp 1,4,16,64 --repeats 2
study cube_area-path scenes/cube_area.toml --integrator path --size 64x48 --reference-spp 2048 \
  --spp 4,8,16,32,64,128 --repeats 2

REF=$OUT/cornell-depth2-reference.exr
"$BIN" render scenes/cornell.toml --size 64x64 --max-depth 2 --spp 8192 --seed 777 -o "$REF" --quiet 2>/dev/null
for integrator in path whitted; do
  study "cornell-depth2-$integrator" scenes/cornell.toml --size 64x64 --max-depth 2 \
    --integrator "$integrator" --reference "$REF" --spp 1,4,16,64,256 --repeats 2
done
rm -f "$REF"

# 5. The analytic scenes against their exact images: no reference noise at all.
study analytic-furnace-path scenes/analytic/furnace.toml --analytic --spp 1,4,16,64,256 --repeats 2
study analytic-sphere_light-path scenes/analytic/sphere_light.toml --analytic \
  --spp 1,4,16,64,256 --repeats 2
study analytic-sphere_light-whitted scenes/analytic/sphere_light.toml --analytic \
  --integrator whitted --spp 1,4,16,64,256 --repeats 2
study analytic-interior_sphere-path scenes/analytic/interior_sphere.toml --analytic \
  --spp 1,4,16,64,256 --repeats 2

estimate_table
