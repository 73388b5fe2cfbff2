#!/usr/bin/env bash
# Equal-time error of distray against Mitsuba 3 (llvm_ad_rgb) on the Cornell box, path tracing:
# which renderer gets closer to the converged image in the same wall time (2, 8 and 30 s).
#
# The scenes: distray's scenes/cornell.toml (Mitsuba's cornell_box() transcribed: 256x256, box
# filter, path tracer, max_depth 8) and mitsuba.cornell_box() with film.rfilter = box and the
# `path` integrator at the same max_depth (both count path segments; Russian roulette from 5),
# rendered by scripts/peers/mitsuba_cornell_error.py. Both on --threads threads (default 2).
#
# Method:
# 1. One high-spp reference per renderer (--ref-spp, default 8192; distray seed 77, Mitsuba
#    seeds 1000003.. in 1024-spp splits), checked against each other (relMSE reference vs
#    reference: the bias between the renderers plus both references' noise).
# 2. Interleaved, spp = 1, 2, 4, ...: distray (`distray converge --reference REF --spp N`, which
#    times the render only, scene loading excluded) and Mitsuba (mi.render + img.numpy() timed,
#    after an untimed warm-up render per call, so Dr.Jit's kernel compilation or cache load is
#    excluded; the warm-up times are reported). Timed renders use seed 1 (then 2, ... with
#    --repeats), not a reference's seed. Each renderer stops after its first render that takes at
#    least the largest budget (or at --max-spp). Each image's relMSE (mean over pixels and
#    channels of (x - ref)^2 / (ref^2 + 1e-2)) is taken against its own reference and against
#    Mitsuba's; distray's image for the second is rendered again untimed with the same seed
#    (distray is deterministic: the script checks that the error against its own reference
#    matches converge's).
# 3. log(relMSE) is interpolated linearly in log(seconds) between neighbouring points, giving the
#    error at exactly each budget; the table has both relMSEs, the ratio mitsuba/distray (> 1:
#    distray more accurate at equal time), and the spp each reached.
#
# Output in target/bench-mitsuba/: results.csv (renderer,spp,seed,seconds,rel_mse,rel_mse_cross,
# rmse: rel_mse against the renderer's own reference, rel_mse_cross distray's against Mitsuba's),
# distray_converge.csv (converge's own rows), mitsuba_warmup.csv, references ref_*.exr, log.txt
# (everything the renderers printed) and summary.txt (printed at the end).
#
# Usage: scripts/bench-mitsuba-error.sh [--quick] [--budgets 2,8,30] [--ref-spp 8192]
#          [--max-spp 16384] [--repeats 1] [--threads 2] [--reuse-refs]
#   --quick       smoke test (about a minute on 2 idle cores): defaults become 512-spp
#                 references, budgets 0.25,0.5,1 s and --max-spp 256 (explicit options win)
#   --reuse-refs  keep existing ref_*_<spp>.exr in the output directory (same --ref-spp)
#                 instead of rendering them again (only safe when distray has not changed)
# Example: scripts/bench-mitsuba-error.sh    (full run, on an idle machine: about 11-13 minutes on
#                                            2 cores: references ~6 min, distray's timed and
#                                            re-rendered ladder to 2048 spp ~4 min, Mitsuba's ~1-2 min)
#          scripts/bench-mitsuba-error.sh --quick
#          scripts/bench-mitsuba-error.sh --ref-spp 16384 --repeats 2   (less reference noise)
# Env:   DISTRAY_PEERS=/path/to/venv   (default /tmp/peers; created with Mitsuba 3.9.1 if missing)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

BUDGETS=2,8,30
REF_SPP=8192
MAX_SPP=16384
for arg in "$@"; do
  if [ "$arg" = --quick ]; then
    # Smoke-test defaults; explicit options still override them.
    BUDGETS=0.25,0.5,1
    REF_SPP=512
    MAX_SPP=256
  fi
done
REPEATS=1
THREADS=2
REUSE=0
QUICK=0
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) QUICK=1 ;;
    --budgets) BUDGETS=$2; shift ;;
    --ref-spp) REF_SPP=$2; shift ;;
    --max-spp) MAX_SPP=$2; shift ;;
    --repeats) REPEATS=$2; shift ;;
    --threads) THREADS=$2; shift ;;
    --reuse-refs) REUSE=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "unknown option: $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done

PEERS=${DISTRAY_PEERS:-/tmp/peers}
PY=$PEERS/bin/python
LLVM=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1
BIN=target/release/distray
SCENE=scenes/cornell.toml
OUT=target/bench-mitsuba
PEER=scripts/peers/mitsuba_cornell_error.py
SEED=1            # timed renders: seeds SEED .. SEED+REPEATS-1
DISTRAY_REF_SEED=77
MITSUBA_REF_SEED=1000003

cargo build --release -q

if [ ! -e "$LLVM" ]; then
  # Dr.Jit's LLVM backend needs LLVM >= 16; Debian 12's default is 15.
  SUDO=; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get install -y libllvm19
fi
export DRJIT_LIBLLVM_PATH=$LLVM
if ! [ -x "$PY" ] || ! "$PY" -c 'import mitsuba, numpy' 2>/dev/null; then
  python3 -m venv "$PEERS"
  "$PEERS/bin/pip" install mitsuba==3.9.1 numpy
fi

mkdir -p "$OUT"
RESULTS=$OUT/results.csv
CONV=$OUT/distray_converge.csv
WARM=$OUT/mitsuba_warmup.csv
LOG=$OUT/log.txt
SUMMARY=$OUT/summary.txt
rm -f "$RESULTS" "$CONV" "$WARM" "$SUMMARY"
: >"$LOG"
echo "renderer,spp,seed,seconds,rel_mse,rel_mse_cross,rmse" >"$RESULTS"
echo "spp,seconds,rmse,rel_mse,est_rel_mse,integrator,seed,pair_rel_mse" >"$CONV"
MAX_BUDGET=$(tr ',' '\n' <<<"$BUDGETS" | sort -g | tail -n 1)
say() { echo "$@" | tee -a "$SUMMARY"; }
jfield() { "$PY" -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$@"; }

say "== distray vs Mitsuba 3.9.1 llvm_ad_rgb, equal-time error, Cornell box 256x256, path, $THREADS threads"
say "   $(date -u +%FT%TZ), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), git $(git rev-parse --short HEAD 2>/dev/null || echo '?')"
say "   budgets $BUDGETS s, references $REF_SPP spp, repeats $REPEATS$([ "$QUICK" = 1 ] && echo ', QUICK MODE (timings not meaningful)')"

# --- 1. References --------------------------------------------------------------------------
REF_D=$OUT/ref_distray_$REF_SPP.exr
REF_M=$OUT/ref_mitsuba_$REF_SPP.exr
SPLIT=$(( REF_SPP > 1024 ? 1024 : REF_SPP ))
if [ $(( REF_SPP % SPLIT )) -ne 0 ]; then echo "--ref-spp must be a multiple of 1024 (or below it)" >&2; exit 2; fi
if [ "$REUSE" = 1 ] && [ -s "$REF_D" ]; then
  say "distray reference: reusing $REF_D"
else
  rm -f "$REF_D"
  "$BIN" render "$SCENE" --spp "$REF_SPP" --seed "$DISTRAY_REF_SEED" --threads "$THREADS" --quiet \
    -o "$REF_D" --stats "$OUT/ref_distray_stats.json" 2>>"$LOG"
  say "distray reference: $REF_SPP spp, seed $DISTRAY_REF_SEED, $("$PY" -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["seconds"], 1))' "$OUT/ref_distray_stats.json") s render time"
fi
if [ "$REUSE" = 1 ] && [ -s "$REF_M" ]; then
  say "mitsuba reference: reusing $REF_M"
else
  rm -f "$REF_M"
  J=$("$PY" "$PEER" reference --spp "$REF_SPP" --splits $(( REF_SPP / SPLIT )) --seed "$MITSUBA_REF_SEED" \
      --threads "$THREADS" -o "$REF_M" 2>>"$LOG")
  say "mitsuba reference: $REF_SPP spp in $(( REF_SPP / SPLIT )) renders, seeds $MITSUBA_REF_SEED.., $(printf '%.1f' "$(jfield "$J" seconds)") s render time"
fi
# Reference vs reference, computed both ways (distray diff, and the Python that scores Mitsuba):
# they must agree, which also checks that both read the EXRs' channels alike.
RR_RUST=$("$BIN" diff --json "$REF_D" "$REF_M" | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["rel_mse"])')
RR_PY=$(jfield "$("$PY" "$PEER" error --reference "$REF_M" "$REF_D" 2>>"$LOG")" rel_mse)
say "distray reference vs mitsuba reference: relMSE $RR_RUST (distray diff), $RR_PY (python)"
"$PY" -c 'import sys; a, b = map(float, sys.argv[1:]); sys.exit(abs(a - b) > 1e-5 * max(abs(a), 1e-30))' \
  "$RR_RUST" "$RR_PY" || { echo "error: distray diff and the Python relMSE disagree" >&2; exit 1; }

# --- 2. Interleaved timed renders ------------------------------------------------------------
run_distray() { # spp; appends REPEATS rows; sets D_MAX_SECONDS
  local spp=$1 step=$OUT/.converge_step.csv img=$OUT/.distray_img.exr
  "$BIN" converge "$SCENE" --reference "$REF_D" --spp "$spp" --repeats "$REPEATS" --seed "$SEED" \
    --threads "$THREADS" -o "$step" 2>>"$LOG"
  tail -n +2 "$step" >>"$CONV"
  D_MAX_SECONDS=0
  local s seconds rmse rel seed j pyrel cross
  while IFS=, read -r s seconds rmse rel _ _ seed; do
    # The same image again, untimed, for its error against Mitsuba's reference.
    "$BIN" render "$SCENE" --spp "$s" --seed "$seed" --threads "$THREADS" --quiet -o "$img" 2>>"$LOG"
    j=$("$PY" "$PEER" error --reference "$REF_D" --cross-reference "$REF_M" "$img" 2>>"$LOG")
    pyrel=$(jfield "$j" rel_mse)
    cross=$(jfield "$j" rel_mse_cross)
    "$PY" -c 'import sys; a, b = map(float, sys.argv[1:]); sys.exit(abs(a - b) > 1e-5 * abs(a))' "$rel" "$pyrel" ||
      { echo "error: distray render (seed $seed, $s spp) is not converge's image: relMSE $pyrel vs $rel" >&2; exit 1; }
    echo "distray,$s,$seed,$seconds,$rel,$cross,$rmse" >>"$RESULTS"
    printf '  distray %6d spp seed %d: %8.3f s  relMSE %.3e  vs mitsuba ref %.3e\n' "$s" "$seed" "$seconds" "$rel" "$cross"
    D_MAX_SECONDS=$seconds
  done < <(tail -n +2 "$step")
  rm -f "$step" "$img"
}
COLD_HOME=$PWD/$OUT/drjit-cold-home
M_CALLS=0
run_mitsuba() { # spp; appends REPEATS rows; sets M_MAX_SECONDS
  local spp=$1 r row home=$HOME
  M_MAX_SECONDS=0
  for ((r = 0; r < REPEATS; r++)); do
    # The first process gets an empty kernel cache (HOME with no .drjit), so its warm-up
    # measures Dr.Jit's compilation from scratch; the rest use the ordinary cache.
    if [ $M_CALLS = 0 ]; then rm -rf "$COLD_HOME"; mkdir -p "$COLD_HOME"; home=$COLD_HOME; else home=$HOME; fi
    M_CALLS=$(( M_CALLS + 1 ))
    row=$(HOME=$home "$PY" "$PEER" render --spp "$spp" --seed $(( SEED + r )) --threads "$THREADS" \
          --reference "$REF_M" --csv "$RESULTS" --warmup-csv "$WARM" 2>>"$LOG")
    IFS=, read -r _ s seed seconds rel _ _ <<<"$row"
    printf '  mitsuba %6d spp seed %d: %8.3f s  relMSE %.3e\n' "$s" "$seed" "$seconds" "$rel"
    M_MAX_SECONDS=$seconds
  done
}
ge() { "$PY" -c 'import sys; sys.exit(not float(sys.argv[1]) >= float(sys.argv[2]))' "$1" "$2"; }

echo "timed renders (interleaved; each renderer stops after a render of >= $MAX_BUDGET s):"
D_ON=1; M_ON=1; spp=1; step=0
while { [ $D_ON = 1 ] || [ $M_ON = 1 ]; } && [ "$spp" -le "$MAX_SPP" ]; do
  # Alternate which renderer goes first, so neither always follows the other.
  for who in $([ $(( step % 2 )) = 0 ] && echo distray mitsuba || echo mitsuba distray); do
    if [ $who = distray ] && [ $D_ON = 1 ]; then
      run_distray "$spp"
      if ge "$D_MAX_SECONDS" "$MAX_BUDGET"; then D_ON=0; fi
    elif [ $who = mitsuba ] && [ $M_ON = 1 ]; then
      run_mitsuba "$spp"
      if ge "$M_MAX_SECONDS" "$MAX_BUDGET"; then M_ON=0; fi
    fi
  done
  spp=$(( spp * 2 )); step=$(( step + 1 ))
done

# --- 3. Summary ------------------------------------------------------------------------------
say ""
"$PY" - "$WARM" <<'PY' | tee -a "$SUMMARY"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
if rows:
    first = rows[0]
    w = [float(x) for r in rows for x in r["warmup_seconds"].split("+")]
    st = [float(r["steady_1spp_seconds"]) for r in rows]
    print(f"Mitsuba JIT warm-up, excluded from every timed render: each of the {len(rows)} Mitsuba processes "
          f"ran an untimed 1-spp warm-up render, then a second untimed 1-spp render, before timing.")
    print(f"  first process, empty kernel cache: warm-up {first['warmup_seconds']} s "
          f"({first['new_kernel_cache_files']} kernels compiled) vs {float(first['steady_1spp_seconds']):.3f} s "
          f"for the second 1-spp render: compilation about "
          f"{float(first['warmup_seconds'].split('+')[0]) - float(first['steady_1spp_seconds']):.2f} s; import and "
          f"scene load {float(first['scene_load_seconds']):.2f} s")
    print(f"  all processes: warm-up {min(w):.3f}..{max(w):.3f} s vs second 1-spp render {min(st):.3f}..{max(st):.3f} s")
    late = sum(int(r["timed_new_kernel_cache_files"]) for r in rows)
    print(f"  kernels compiled during timed renders: {late}" + ("" if late == 0 else "  <-- WARNING: warm-up incomplete"))
PY
say ""
"$PY" "$PEER" summary --csv "$RESULTS" --budgets "$BUDGETS" --ref-spp "distray=$REF_SPP,mitsuba=$REF_SPP" \
  --ref-vs-ref "$RR_PY" -o "$SUMMARY" 2>>"$LOG" >/dev/null
echo
echo "== summary ($SUMMARY)"
cat "$SUMMARY"
