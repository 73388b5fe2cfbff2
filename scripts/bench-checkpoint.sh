#!/usr/bin/env bash
# What checkpoints cost on a 3840x2160 frame: the checkpoint's size, its write time (clone,
# encode, write, fsync, rename: the server stalls for all of it while the workers go on with
# the tasks they hold), and the render time with checkpoints against without.
#
# Renders the Cornell box at 3840x2160 (path, --spp SPP, default 8, 2 threads), alternately
# with --no-checkpoint and with --checkpoint-every EVERY (default 10 s, six times the default
# rate, so that the cost shows above the noise), REPS times each (default 2), and reports the
# median render seconds of each, the overhead per checkpoint, and that overhead as a share of
# the default 60 s interval.
# Usage: [DISTRAY_BIN=PATH] scripts/bench-checkpoint.sh [SPP] [EVERY] [REPS]     (about 5 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SPP=${1:-8}
EVERY=${2:-10}
REPS=${3:-2}
# shellcheck source=scripts/bench-lib.sh
. scripts/bench-lib.sh
bench_build target/bench-checkpoint
# DISTRAY_BIN=PATH measures another build (an older one, for a before/after).
BIN=${DISTRAY_BIN:-$BIN}
render() { # mode rep
  local mode=$1 rep=$2 flags=(--no-checkpoint)
  [ "$mode" = ckpt ] && flags=(--checkpoint-every "$EVERY" --checkpoint "$OUT/frame.ckpt")
  "$BIN" render scenes/cornell.toml --size 3840x2160 --spp "$SPP" --threads 2 --quiet \
    --stats "$OUT/$mode-$rep.json" -o "$OUT/$mode-$rep.exr" "${flags[@]}" 2>"$OUT/$mode-$rep.log"
  json_field "$OUT/$mode-$rep.json" seconds
}
none=() ckpt=()
for rep in $(seq "$REPS"); do
  none+=("$(render none "$rep")")
  ckpt+=("$(render ckpt "$rep")")
  cmp "$OUT/none-$rep.exr" "$OUT/ckpt-$rep.exr" || { echo "images differ" >&2; exit 1; }
done
python3 - "$EVERY" "$OUT" "${none[*]}" "${ckpt[*]}" <<'PY'
import glob, re, statistics, sys
every, out = float(sys.argv[1]), sys.argv[2]
none = [float(x) for x in sys.argv[3].split()]
ckpt = [float(x) for x in sys.argv[4].split()]
writes, sizes, cpus, copies = [], [], [], []
for f in glob.glob(f"{out}/ckpt-*.log"):
    text = open(f).read()
    for m in re.finditer(r"checkpoint written in ([0-9.]+) s \(([0-9.]+) MB(?:; CPU ([0-9.]+) s, the film's copy ([0-9.]+) s)?", text):
        writes.append(float(m.group(1))); sizes.append(float(m.group(2)))
        if m.group(3):
            cpus.append(float(m.group(3))); copies.append(float(m.group(4)))
n = len(writes) / max(1, len(ckpt))
tn, tc = statistics.median(none), statistics.median(ckpt)
per = (tc - tn) / n if n else float("nan")
print(f"3840x2160 checkpoint: {statistics.median(sizes):.1f} MB, write {statistics.median(writes):.3f} s "
      f"median ({min(writes):.3f}-{max(writes):.3f}, {len(writes)} writes)")
print(f"render seconds: no checkpoints {tn:.2f} (runs {none}), every {every:g} s {tc:.2f} (runs {ckpt}), "
      f"{n:.1f} checkpoints per render")
print(f"overhead: {100*(tc-tn)/tn:+.2f}% at every {every:g} s; {per:.3f} s per checkpoint, "
      f"{100*per/60:.2f}% of render time at the default 60 s")
if cpus:
    # The CPU the render loses, free of the wall-clock noise: per checkpoint, the server's copy
    # plus the writer's encode and write, out of the 60 s x cores the render has between two.
    import os
    cores = os.cpu_count() or 1
    cpu = statistics.median(cpus)
    print(f"CPU per checkpoint: {cpu:.3f} s median ({min(cpus):.3f}-{max(cpus):.3f}; the film's copy "
          f"{statistics.median(copies):.3f} s), {100*cpu/(60*cores):.2f}% of the render's CPU at the default 60 s "
          f"on {cores} cores")
PY
