# Shared by scripts/scaling.sh and scripts/bench-capacity.sh (source it from the repository
# root): builds distray with MPI, makes a scratch folder, and runs one render on two 1-thread
# workers over TCP or MPI.
#   dist_tcp OUT STATS SCENE FLAGS...   distray serve --wait-workers 2 + two `work --threads 1`
#   dist_mpi OUT STATS SCENE FLAGS...   mpirun -np 3 distray render --threads 1
cargo build --release --features mpi -q
bin="$PWD/target/release/distray"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
port=$((20000 + RANDOM % 20000))

dist_tcp() {
  local out="$1" stats="$2" scene="$3"; shift 3
  port=$((port + 1))
  timeout 900 "$bin" serve "$scene" --quiet --listen "127.0.0.1:$port" --wait-workers 2 \
    -o "$out" --stats "$stats" "$@" 2>/dev/null &
  local server=$!
  timeout 900 "$bin" work --connect "127.0.0.1:$port" --threads 1 --retry 10 &
  local w1=$!
  timeout 900 "$bin" work --connect "127.0.0.1:$port" --threads 1 --retry 10 &
  local w2=$!
  wait "$server" "$w1" "$w2"
}

dist_mpi() {
  local out="$1" stats="$2" scene="$3"; shift 3
  timeout 900 mpirun --oversubscribe -np 3 "$bin" render "$scene" --quiet --threads 1 \
    -o "$out" --stats "$stats" "$@"
}
