#!/usr/bin/env bash
# Runs the cargo-fuzz targets of fuzz/ (see README.md "Fuzzing"), as many at once as there
# are cores (FUZZ_JOBS to choose), each for SECONDS.
#
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
#   SECONDS  how long to fuzz each target (default 20)
#   TARGET   any of the targets in fuzz/Cargo.toml (default: all of them)
#
# Works on stable Rust: `--sanitizer none` needs no nightly flag (the code under test is safe
# Rust, so AddressSanitizer would add little but a 2x slowdown). Installs cargo-fuzz with
# `cargo install cargo-fuzz --locked --debug` when it is missing (the driver's own speed does
# not matter, and a debug build of it compiles in far less time). Where cargo-fuzz cannot be installed
# or cannot build the targets, it says so, replays the committed corpus with
# `cargo test --profile ci --features fuzzing --test it fuzz_corpus::` instead and exits 0.
#
# New inputs go to fuzz/target/new-corpus/TARGET (ignored by git), not into the committed
# corpus; to keep them: `cargo fuzz cmin TARGET` after copying them into fuzz/corpus/TARGET.
# Crashes are written to fuzz/artifacts/TARGET/; the script goes on with the next target and
# exits 1 at the end if any target failed. Runs at `nice -n 10`; each target's output is
# printed when it ends.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$PWD

SECS=${1:-20}
shift || true
if ! [[ $SECS =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz.sh [SECONDS] [TARGET...]" >&2
  exit 2
fi
if [ $# -gt 0 ]; then
  TARGETS=("$@")
else
  mapfile -t TARGETS < <(sed -n 's/^name = "\(.*\)"$/\1/p' fuzz/Cargo.toml | grep -v '^distray-fuzz$')
fi

replay() {
  echo "fuzz.sh: $1; replaying the committed corpus instead" >&2
  cd "$ROOT"
  cargo test --profile ci --features fuzzing --test it fuzz_corpus::
  exit 0
}

if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "fuzz.sh: installing cargo-fuzz" >&2
  cargo install cargo-fuzz --locked --debug || replay "cargo-fuzz cannot be installed"
fi

FLAGS=(--release --sanitizer none)
cd fuzz
nice -n 10 cargo fuzz build "${FLAGS[@]}" || replay "cargo fuzz cannot build the targets"

max_len() {
  case $1 in
    ply | obj | gltf) echo 65536 ;;
    scene_toml | camera_toml) echo 16384 ;;
    *) echo 8192 ;;
  esac
}

# One target: its output in target/fuzz-logs/TARGET.log, its status as the exit code.
fuzz_one() {
  local t=$1 new="target/new-corpus/$1"
  local seeds=("corpus/$t")
  mkdir -p "$new"
  [ -d "regressions/$t" ] && seeds+=("regressions/$t")
  nice -n 10 cargo fuzz run "${FLAGS[@]}" "$t" "$new" "${seeds[@]}" -- \
    -max_total_time="$SECS" -rss_limit_mb=4096 -timeout=10 -max_len="$(max_len "$t")" \
    -print_final_stats=1 >"target/fuzz-logs/$t.log" 2>&1
}

JOBS=${FUZZ_JOBS:-$(nproc)}
mkdir -p target/fuzz-logs
failed=()
declare -A running=()
# Waits for one running target, prints its log, and records a failure.
reap() {
  local pid t
  wait -n -p pid "${!running[@]}" && rc=0 || rc=$?
  t=${running[$pid]}
  unset "running[$pid]"
  echo "== $t: ${SECS}s" >&2
  cat "target/fuzz-logs/$t.log" >&2
  [ "$rc" -eq 0 ] || failed+=("$t")
}
for t in "${TARGETS[@]}"; do
  [ -d "corpus/$t" ] || { echo "fuzz.sh: no target $t (no fuzz/corpus/$t)" >&2; failed+=("$t"); continue; }
  [ ${#running[@]} -lt "$JOBS" ] || reap
  fuzz_one "$t" &
  running[$!]=$t
done
while [ ${#running[@]} -gt 0 ]; do
  reap
done

if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: failed: ${failed[*]} (inputs in fuzz/artifacts/)" >&2
  exit 1
fi
echo "fuzz.sh: ${#TARGETS[@]} targets ran ${SECS}s each without a crash" >&2
