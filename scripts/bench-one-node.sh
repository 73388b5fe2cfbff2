#!/usr/bin/env bash
# One node, the simplest distributed runs against a local render (issue 17's one-node
# targets): Cornell 256x256, path tracing, SPP samples (default 256), in ROUNDS interleaved
# rounds (default 3) of
#   local       distray render --threads 2
#   mpi 1x2     mpirun -np 2: rank 0 and one worker of 2 threads
#   mpi 2x1     mpirun -np 3 --threads 1: two 1-thread workers
#   tcp 1x2     distray serve + one `work --threads 2`
#   tcp 2x1     distray serve + two `work --threads 1`
# For each run it prints the render's own time (the `seconds` of --stats: from the first task
# to the last result, without mpirun starting the ranks or the scene's load) and the wall time
# of the whole command, then each distributed run's ratio to the local run of its round. The
# targets: one 2-thread worker within 2% of local, two 1-thread workers within 5%, in every
# round.
#
# Usage: scripts/bench-one-node.sh [SPP] [ROUNDS]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SPP=${1:-256}
ROUNDS=${2:-3}
# shellcheck source=scripts/dist-bench-lib.sh
. scripts/dist-bench-lib.sh
scene=scenes/cornell.toml
common=(--spp "$SPP" --quiet)

now() { date +%s.%N; }
# run NAME CMD...: runs CMD, appends "NAME seconds wall" to $work/times.
run() {
  local name="$1"; shift
  local t0 t1
  t0=$(now)
  "$@" >/dev/null
  t1=$(now)
  python3 - "$name" "$work/$name.json" "$t0" "$t1" >>"$work/times" <<'PY'
import json, sys
name, stats, t0, t1 = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
print(name, json.load(open(stats))["seconds"], t1 - t0)
PY
}
tcp() {
  local name="$1" workers="$2" threads="$3"
  port=$((port + 1))
  timeout 900 "$bin" serve "$scene" "${common[@]}" --listen "127.0.0.1:$port" \
    --wait-workers "$workers" -o "$work/$name.png" --stats "$work/$name.json" 2>/dev/null &
  local pids=($!)
  for _ in $(seq "$workers"); do
    timeout 900 "$bin" work --connect "127.0.0.1:$port" --threads "$threads" --retry 10 \
      2>/dev/null &
    pids+=($!)
  done
  wait "${pids[@]}"
}

echo "== Cornell 256x256, $SPP spp, path, $ROUNDS rounds (load: $(cut -d' ' -f1-3 /proc/loadavg))"
: >"$work/times"
for r in $(seq "$ROUNDS"); do
  echo "round $r" >>"$work/times"
  run local "$bin" render "$scene" "${common[@]}" --threads 2 -o "$work/local.png" \
    --stats "$work/local.json"
  run mpi-1x2 timeout 900 mpirun -np 2 "$bin" render "$scene" "${common[@]}" --threads 2 \
    -o "$work/mpi-1x2.png" --stats "$work/mpi-1x2.json"
  run mpi-2x1 timeout 900 mpirun --oversubscribe -np 3 "$bin" render "$scene" "${common[@]}" \
    --threads 1 -o "$work/mpi-2x1.png" --stats "$work/mpi-2x1.json"
  run tcp-1x2 tcp tcp-1x2 1 2
  run tcp-2x1 tcp tcp-2x1 2 1
  for n in mpi-1x2 mpi-2x1 tcp-1x2 tcp-2x1; do
    cmp -s "$work/local.png" "$work/$n.png" || { echo "$n: not the local image" >&2; exit 1; }
  done
done
python3 - "$work/times" <<'PY'
import sys
rounds, cur = [], None
for line in open(sys.argv[1]):
    f = line.split()
    if f[0] == "round":
        cur = {}; rounds.append(cur)
    else:
        cur[f[0]] = (float(f[1]), float(f[2]))
limit = {"mpi-1x2": 0.02, "tcp-1x2": 0.02, "mpi-2x1": 0.05, "tcp-2x1": 0.05}
print(f"{'run':8s} " + " ".join(f"{'round ' + str(i + 1):>24s}" for i in range(len(rounds))))
print(f"{'':8s} " + " ".join(f"{'render s (ratio)':>16s} {'wall s':>7s}" for _ in rounds))
met = {}
for name in ["local", "mpi-1x2", "mpi-2x1", "tcp-1x2", "tcp-2x1"]:
    cells = []
    for r in rounds:
        s, w = r[name]
        ratio = s / r["local"][0]
        if name != "local":
            met.setdefault(name, []).append(ratio - 1 <= limit[name])
        cells.append(f"{s:8.3f} ({ratio:5.3f}) {w:7.2f}")
    print(f"{name:8s} " + " ".join(cells))
for name, ok in met.items():
    print(f"{name}: within {limit[name]:.0%} of local in {sum(ok)} of {len(ok)} rounds")
PY
