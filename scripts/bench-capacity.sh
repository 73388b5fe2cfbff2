#!/usr/bin/env bash
# Server capacity: how many pixels per second rank 0 can hand out and collect.
#
# Renders with the hidden `constant` integrator (every sample is 1, no ray is traced), so
# the workers' cost is nearly nothing and the render's speed is that of the server and the
# transport: encoding, the wire, decoding, checking each result and adding it to the film.
# Two 1-thread workers, over TCP and over MPI (mpirun -np 3), side by side in one run.
# Target: 20 M pixels/s or more.
#
# Usage: scripts/bench-capacity.sh [--size WxH] [--spp N] [--repeats N]
#   defaults: 4096x4096 at 1 spp, 3 repeats (median reported).
# Needs: cargo, OpenMPI (mpirun), python3. Run on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

size=4096x4096
spp=1
repeats=3
while [ $# -gt 0 ]; do
  case "$1" in
    --size) size="$2"; shift 2 ;;
    --spp) spp="$2"; shift 2 ;;
    --repeats) repeats="$2"; shift 2 ;;
    *) echo "usage: $0 [--size WxH] [--spp N] [--repeats N]" >&2; exit 2 ;;
  esac
done

cargo build --release --features mpi -q
bin="$PWD/target/release/distray"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
port=$((20000 + RANDOM % 20000))
flags=(scenes/cornell.toml --quiet --integrator constant --size "$size" --spp "$spp")

report() { # transport stats...
  python3 - "$@" <<'EOF'
import json, statistics, sys
name, files = sys.argv[1], sys.argv[2:]
runs = [json.load(open(f)) for f in files]
rate = statistics.median(r["camera_samples"] / r["seconds"] for r in runs)
px = statistics.median(r["width"] * r["height"] / r["seconds"] for r in runs)
cpu = statistics.median(r["server_cpu_share"] for r in runs)
r = runs[0]
per_task = statistics.median(r["server_cpu_seconds"] / r["tasks"] for r in runs)
print(f"| {name} | {px/1e6:.1f} | {rate/1e6:.1f} | {r['tasks']} | {1e6*per_task:.1f} | {100*cpu:.0f}% | "
      f"{(r['bytes_sent']+r['bytes_received'])/(r['width']*r['height']):.1f} |")
EOF
}

printf 'server capacity, %s at %s spp, two 1-thread workers (median of %s)\n\n' "$size" "$spp" "$repeats"
printf '| transport | M pixels/s | M samples/s | tasks | server CPU µs/task | server CPU share | bytes/px |\n'
printf '|---|---|---|---|---|---|---|\n'

tcp=()
for r in $(seq "$repeats"); do
  port=$((port + 1))
  st="$work/tcp-$r.json"
  timeout 600 "$bin" serve "${flags[@]}" --listen "127.0.0.1:$port" --wait-workers 2 -o "$work/tcp.exr" --stats "$st" 2>/dev/null &
  s=$!
  timeout 600 "$bin" work --connect "127.0.0.1:$port" --threads 1 --retry 10 & a=$!
  timeout 600 "$bin" work --connect "127.0.0.1:$port" --threads 1 --retry 10 & b=$!
  wait "$s" "$a" "$b"
  tcp+=("$st")
done
report tcp "${tcp[@]}"

mpi=()
for r in $(seq "$repeats"); do
  st="$work/mpi-$r.json"
  timeout 600 mpirun --oversubscribe -np 3 "$bin" render "${flags[@]}" --threads 1 -o "$work/mpi.exr" --stats "$st" 2>/dev/null
  mpi+=("$st")
done
report mpi "${mpi[@]}"

local_st="$work/local.json"
"$bin" render "${flags[@]}" --threads 2 -o "$work/local.exr" --stats "$local_st" 2>/dev/null
report "local (in-process)" "$local_st"
