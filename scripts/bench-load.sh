#!/usr/bin/env bash
# Load: 32 TCP workers of one thread each against one server on loopback, rendering the
# Cornell box, side by side with a local render on 2 threads (the same machine's cores, no
# network). Checks that the two images are byte-identical and that every pixel was rendered
# once, and reports for each run the render seconds, the ratio of the two, the server's CPU
# share (its loop and connection threads over the render time) and its peak resident memory.
# Usage: scripts/bench-load.sh [WORKERS] [SIZE] [SPP] [REPS]   (defaults 32 512x512 64 3)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
WORKERS=${1:-32}
SIZE=${2:-512x512}
SPP=${3:-64}
REPS=${4:-3}
# shellcheck source=scripts/bench-lib.sh
. scripts/bench-lib.sh
bench_build target/bench-load
ARGS=(scenes/cornell.toml --size "$SIZE" --spp "$SPP" --quiet --no-checkpoint)
for rep in $(seq "$REPS"); do
  "$BIN" render "${ARGS[@]}" --threads 2 --stats "$OUT/local-$rep.json" -o "$OUT/local-$rep.exr"
  "$BIN" serve "${ARGS[@]}" --listen 127.0.0.1:0 --wait-workers "$WORKERS" \
    --stats "$OUT/tcp-$rep.json" -o "$OUT/tcp-$rep.exr" 2>"$OUT/serve-$rep.log" &
  server=$!
  addr=""
  for _ in $(seq 200); do
    addr=$(sed -n 's/^distray: listening on //p' "$OUT/serve-$rep.log")
    [ -n "$addr" ] && break
    sleep 0.05
  done
  [ -n "$addr" ] || { cat "$OUT/serve-$rep.log" >&2; exit 1; }
  pids=()
  for _ in $(seq "$WORKERS"); do
    "$BIN" work --connect "$addr" --threads 1 2>>"$OUT/workers-$rep.log" &
    pids+=($!)
  done
  wait "$server"
  for p in "${pids[@]}"; do wait "$p"; done
  cmp "$OUT/local-$rep.exr" "$OUT/tcp-$rep.exr" || { echo "images differ" >&2; exit 1; }
done
python3 - "$OUT" "$REPS" "$WORKERS" "$SIZE" "$SPP" <<'PY'
import json, statistics, sys
out, reps, workers, size, spp = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
w, h = map(int, size.split("x"))
rows = []
for r in range(1, reps + 1):
    l = json.load(open(f"{out}/local-{r}.json"))
    t = json.load(open(f"{out}/tcp-{r}.json"))
    px = sum(x["pixels"] for x in t["workers"])
    assert px == w * h, f"run {r}: {px} pixels rendered of {w*h}"
    assert not t["dropped_workers"] and t["requeued_tasks"] == 0, t["dropped_workers"]
    assert len(t["workers"]) == int(workers), len(t["workers"])
    share = 100 * t["server_cpu_seconds"] / t["seconds"]
    rows.append((l["seconds"], t["seconds"], share, t["server_peak_rss_bytes"] / 2**20, t["tasks"]))
    print(f"run {r}: local 2 threads {l['seconds']:.2f} s, tcp {workers}x1 {t['seconds']:.2f} s "
          f"(tcp/local {t['seconds']/l['seconds']:.3f}), {t['tasks']} tasks, server CPU "
          f"{t['server_cpu_seconds']:.3f} s = {share:.2f}%, peak RSS {rows[-1][3]:.1f} MiB, "
          f"{t['bytes_received']/2**20:.1f} MiB received")
med = lambda i: statistics.median(x[i] for x in rows)
print(f"median: Cornell {size} {spp} spp; local {med(0):.2f} s, {workers} TCP workers {med(1):.2f} s, "
      f"ratio {med(1)/med(0):.3f}; server CPU {med(2):.2f}%, peak RSS {med(3):.1f} MiB; "
      f"images byte-identical, every pixel rendered once")
PY
