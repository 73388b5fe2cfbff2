#!/usr/bin/env bash
# Runs every test of distray: rustfmt check, clippy with -D warnings (with and without the
# `mpi` feature), then the unit and integration tests in release mode with `--features mpi`
# (the MPI tests launch `timeout 300 mpirun --oversubscribe -np N`), and the tests of the
# default build that differ from it (an mpirun launch of a build without MPI). First it checks
# that scripts/gen_assets.py still generates the committed scene assets. Installs what it
# needs when it is missing:
#   - the rustfmt and clippy components (rustup);
#   - OpenMPI and libclang (apt-get), which the `mpi` cargo feature builds against;
#   - python3 (apt-get), for the asset check;
#   - slurm-wlm and munge (apt-get, by scripts/test-slurm.sh, which needs root), for the
#     SLURM tests on a one-node cluster on localhost.
# Usage: scripts/test.sh            (from anywhere; it works in the repository root)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

log() { printf '\n== [%ds] %s\n' "$SECONDS" "$*" >&2; }

ensure_apt() {
  local missing=()
  command -v mpirun >/dev/null 2>&1 || missing+=(openmpi-bin)
  [ -e /usr/include/x86_64-linux-gnu/mpi.h ] || [ -e /usr/lib/x86_64-linux-gnu/openmpi/include/mpi.h ] || missing+=(libopenmpi-dev)
  command -v python3 >/dev/null 2>&1 || missing+=(python3)
  compgen -G '/usr/lib/llvm-*/lib/libclang.so*' >/dev/null || compgen -G '/usr/lib/x86_64-linux-gnu/libclang-[0-9]*.so*' >/dev/null || missing+=(libclang-dev)
  if [ ${#missing[@]} -gt 0 ]; then
    log "installing ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

ensure_rust_components() {
  cargo fmt --version >/dev/null 2>&1 || rustup component add rustfmt
  cargo clippy --version >/dev/null 2>&1 || rustup component add clippy
}

ensure_rust_components
ensure_apt

log "scene assets: scripts/gen_assets.py --check (regenerated, compared with the committed ones)"
python3 scripts/gen_assets.py --check >/dev/null || python3 scripts/gen_assets.py --check

log "glTF Cornell box: scripts/gen_cornell_gltf.py --check (regenerated from the OBJ meshes, compared)"
python3 scripts/gen_cornell_gltf.py --check

log "README layout: scripts/gen_layout.py --check (regenerated from the modules' docs)"
python3 scripts/gen_layout.py --check

log "cargo fmt --check"
cargo fmt --all -- --check

log "cargo clippy --all-targets -- -D warnings"
cargo clippy --release --all-targets -- -D warnings
cargo clippy --release --all-targets --features mpi,fuzzing,test-hooks -- -D warnings

log "cargo test --profile ci --features mpi,fuzzing,test-hooks"
cargo test --profile ci --features mpi,fuzzing,test-hooks

log "cargo test --profile ci (default features: no MPI)"
cargo test --profile ci --test it distributed::

log "fuzz smoke: scripts/fuzz.sh 20 (every cargo-fuzz target for 20 s; the corpora are also replayed by tests/it/fuzz_corpus.rs)"
bash scripts/fuzz.sh 20

log "SLURM: scripts/test-slurm.sh (a one-node cluster on localhost)"
if [ "$(id -u)" -eq 0 ]; then
  PROFILE=ci FEATURES=mpi,fuzzing,test-hooks bash scripts/test-slurm.sh
else
  echo "test.sh: NOT RUN: scripts/test-slurm.sh needs root (it installs slurm-wlm and munge and runs the daemons)" >&2
fi

log "all tests passed"
