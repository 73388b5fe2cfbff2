# Shared by the single-machine benchmarks (bench.sh, bench-seed.sh, bench-checkpoint.sh,
# bench-load.sh) and accuracy.sh; source it from the repository root.
#   bench_build [OUT]    builds the release binary, sets BIN to it, and with OUT sets OUT and
#                        makes that folder
#   json_field JSON KEY  prints one top-level field of a JSON file (a --stats file)

bench_build() {
  cargo build --release -q
  BIN=target/release/distray
  if [ $# -gt 0 ]; then
    OUT=$1
    mkdir -p "$OUT"
  fi
}

json_field() {
  python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"
}
