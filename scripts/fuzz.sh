#!/usr/bin/env bash
# Runs the cargo-fuzz targets of fuzz/ (see README.md "Fuzzing"), one after the other.
#
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
#   SECONDS  how long to fuzz each target (default 20)
#   TARGET   any of the targets in fuzz/Cargo.toml (default: all of them)
#
# Works on stable Rust: `--sanitizer none` needs no nightly flag (the code under test is safe
# Rust, so AddressSanitizer would add little but a 2x slowdown). Installs cargo-fuzz with
# `cargo install cargo-fuzz --locked` when it is missing. Where cargo-fuzz cannot be installed
# or cannot build the targets, it says so, replays the committed corpus with
# `cargo test --profile ci --features fuzzing --test it fuzz_corpus::` instead and exits 0.
#
# New inputs go to fuzz/target/new-corpus/TARGET (ignored by git), not into the committed
# corpus; to keep them: `cargo fuzz cmin TARGET` after copying them into fuzz/corpus/TARGET.
# Crashes are written to fuzz/artifacts/TARGET/; the script goes on with the next target and
# exits 1 at the end if any target failed. Runs at `nice -n 10`, one target at a time.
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
  cargo install cargo-fuzz --locked || replay "cargo-fuzz cannot be installed"
fi

FLAGS=(--release --sanitizer none)
cd fuzz
nice -n 10 cargo fuzz build "${FLAGS[@]}" || replay "cargo fuzz cannot build the targets"

max_len() {
  case $1 in
    ply | obj) echo 65536 ;;
    scene_toml | camera_toml) echo 16384 ;;
    *) echo 8192 ;;
  esac
}

failed=()
for t in "${TARGETS[@]}"; do
  [ -d "corpus/$t" ] || { echo "fuzz.sh: no target $t (no fuzz/corpus/$t)" >&2; failed+=("$t"); continue; }
  new="target/new-corpus/$t"
  mkdir -p "$new"
  seeds=("corpus/$t")
  [ -d "regressions/$t" ] && seeds+=("regressions/$t")
  echo "== $t: ${SECS}s" >&2
  if ! nice -n 10 cargo fuzz run "${FLAGS[@]}" "$t" "$new" "${seeds[@]}" -- \
    -max_total_time="$SECS" -rss_limit_mb=4096 -timeout=10 -max_len="$(max_len "$t")" \
    -print_final_stats=1; then
    failed+=("$t")
  fi
done

if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: failed: ${failed[*]} (inputs in fuzz/artifacts/)" >&2
  exit 1
fi
echo "fuzz.sh: ${#TARGETS[@]} targets ran ${SECS}s each without a crash" >&2
