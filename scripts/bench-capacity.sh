#!/usr/bin/env bash
# Server capacity: how many pixels per second rank 0 can hand out and collect.
#
# Renders with the hidden `constant` integrator (every sample is 1, no ray is traced), so
# the workers' cost is nearly nothing and the render's speed is that of the server and the
# transport: encoding, the wire, decoding, checking each result and adding it to the film.
# Two 1-thread workers, over TCP and over MPI (mpirun -np 3), side by side in one run.
# Targets: 20 M pixels/s or more (issue 2), 50 M (issue 17; not met on the 2-core VM, where
# the server and both workers share the cores: docs/scaling.md).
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

# shellcheck source=scripts/dist-bench-lib.sh
. scripts/dist-bench-lib.sh
flags=(--integrator constant --size "$size" --spp "$spp")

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
mpi=()
for r in $(seq "$repeats"); do
  dist_tcp "$work/tcp.exr" "$work/tcp-$r.json" scenes/cornell.toml "${flags[@]}"
  tcp+=("$work/tcp-$r.json")
  dist_mpi "$work/mpi.exr" "$work/mpi-$r.json" scenes/cornell.toml "${flags[@]}" 2>/dev/null
  mpi+=("$work/mpi-$r.json")
done
report tcp "${tcp[@]}"
report mpi "${mpi[@]}"

local_st="$work/local.json"
"$bin" render scenes/cornell.toml --quiet "${flags[@]}" --threads 2 -o "$work/local.exr" --stats "$local_st" 2>/dev/null
report "local (in-process)" "$local_st"
