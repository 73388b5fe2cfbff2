#!/usr/bin/env bash
# Distributed against local speed, side by side in one run.
#
# For each scene (the Cornell box, every seed scene present in scenes/, and a tiny 1-spp
# render) it renders the same image three ways and prints one table row:
#   - local:  distray render --threads 2
#   - mpi:    mpirun -np 3 (rank 0 serves, two 1-thread worker ranks)
#   - tcp:    distray serve --wait-workers 2 + two `distray work --threads 1`
# Columns: render seconds of each (the `seconds` of --stats: first ready worker to last
# result, loading excluded; median of --repeats runs, the modes interleaved), the ratio
# local/distributed (1.0 = as fast as local), the workers' idle share of their thread time
# (the schedule's own loss, free of the machine's speed), the server's CPU share of the
# render's wall time, and bytes on the wire per pixel (both directions, at the server). Every distributed image is checked to be
# byte-identical to the local one.
#
# Usage: scripts/scaling.sh [--repeats N] [--quick]
#   --quick   small sizes, for a smoke test (seconds, not minutes)
# Needs: cargo, OpenMPI (mpirun), python3. Run on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

repeats=5
quick=0
while [ $# -gt 0 ]; do
  case "$1" in
    --repeats) repeats="$2"; shift 2 ;;
    --quick) quick=1; shift ;;
    *) echo "usage: $0 [--repeats N] [--quick]" >&2; exit 2 ;;
  esac
done

# shellcheck source=scripts/dist-bench-lib.sh
. scripts/dist-bench-lib.sh

# name|scene|flags  (sizes chosen to render for about 10-30 s locally on 2 cores)
cases=("cornell|scenes/cornell.toml|--size 512x512 --spp 128"
       "cornell-whitted|scenes/cornell.toml|--size 512x512 --spp 256 --integrator whitted"
       "tiny-1spp|scenes/cornell.toml|--size 512x512 --spp 1")
if [ "$quick" = 1 ]; then
  cases=("cornell|scenes/cornell.toml|--size 128x128 --spp 16"
         "tiny-1spp|scenes/cornell.toml|--size 256x256 --spp 1")
fi
for s in scenes/*.toml; do
  n="$(basename "$s" .toml)"
  [ "$n" = cornell ] && continue
  if [ "$quick" = 1 ]; then cases+=("$n|$s|--size 160x120 --spp 4"); else cases+=("$n|$s|"); fi
done


run_local() { # out stats flags...
  local out="$1" stats="$2"; shift 2
  "$bin" render "$scene" --quiet --threads 2 -o "$out" --stats "$stats" "$@"
}
run_mpi() { local out="$1" stats="$2"; shift 2; dist_mpi "$out" "$stats" "$scene" "$@"; }
run_tcp() { local out="$1" stats="$2"; shift 2; dist_tcp "$out" "$stats" "$scene" "$@"; }


printf '| scene | flags | local s | mpi s | tcp s | local/mpi | local/tcp | idle mpi | idle tcp | server CPU mpi | server CPU tcp | bytes/px mpi | bytes/px tcp |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|---|---|\n'
for c in "${cases[@]}"; do
  IFS='|' read -r name scene flags <<<"$c"
  # shellcheck disable=SC2206
  f=($flags)
  # Repeats interleave the three modes, so a drift in the machine's speed hits all alike.
  for r in $(seq "$repeats"); do
    for mode in local mpi tcp; do
      out="$work/$name-$mode-$r.exr"
      "run_$mode" "$out" "$work/$name-$mode-$r.json" "${f[@]}" 2>/dev/null
      if [ "$mode" != local ]; then
        cmp -s "$out" "$work/$name-local-1.exr" || { echo "$name: $mode image differs from local" >&2; exit 1; }
      fi
    done
  done
  python3 - "$name" "$flags" "$work" "$repeats" <<'EOF'
import json, statistics, sys
name, flags, work, repeats = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
runs = {m: [json.load(open(f"{work}/{name}-{m}-{r}.json")) for r in range(1, repeats + 1)]
        for m in ("local", "mpi", "tcp")}
sec = {m: statistics.median(d["seconds"] for d in rs) for m, rs in runs.items()}
med = lambda m, f: statistics.median(f(d) for d in runs[m])
# Thread time the workers spent waiting, as a share of all their thread time: the schedule's
# own loss, free of the machine's speed.
idle = lambda d: sum(w["idle_seconds"] for w in d["workers"]) / max(
    1e-12, sum(w["idle_seconds"] + w["busy_seconds"] for w in d["workers"]))
bpp = lambda d: (d["bytes_sent"] + d["bytes_received"]) / (d["width"] * d["height"])
print(f"| {name} | `{flags or 'scene defaults'}` | {sec['local']:.3f} | {sec['mpi']:.3f} | "
      f"{sec['tcp']:.3f} | {sec['local']/sec['mpi']:.3f} | {sec['local']/sec['tcp']:.3f} | "
      f"{100*med('mpi', idle):.2f}% | {100*med('tcp', idle):.2f}% | "
      f"{100*med('mpi', lambda d: d['server_cpu_share']):.2f}% | "
      f"{100*med('tcp', lambda d: d['server_cpu_share']):.2f}% | "
      f"{med('mpi', bpp):.1f} | {med('tcp', bpp):.1f} |")
EOF
done

# Open MPI's own blocking probe spins: rank 0's CPU share with it, on the first case.
IFS='|' read -r name scene flags <<<"${cases[0]}"
# shellcheck disable=SC2206
f=($flags)
st="$work/spin.json"
DISTRAY_MPI_WAIT=spin run_mpi "$work/spin.exr" "$st" "${f[@]}" 2>/dev/null
cmp -s "$work/spin.exr" "$work/$name-local-1.exr" || { echo "spin-wait image differs" >&2; exit 1; }
python3 - "$name" "$st" <<'EOF'
import json, sys
d = json.load(open(sys.argv[2]))
print(f"\n{sys.argv[1]}, mpirun -np 3 with DISTRAY_MPI_WAIT=spin (MPI's blocking probe at rank 0): "
      f"{d['seconds']:.3f} s, server CPU {100*d['server_cpu_share']:.1f}% of the render's wall time")
EOF
