#!/usr/bin/env bash
# slurm/render-tcp.sbatch: the same render as slurm/render.sbatch over distray's TCP transport,
# for sites whose MPI is broken: the server runs in this script on the first node, and one
# `distray work` per task is started through srun. Same image, byte for byte.
#
# Usage:   sbatch [SBATCH OPTIONS] slurm/render-tcp.sbatch SCENE OUTPUT [RENDER FLAGS...]
#    or:   SCENE=... OUTPUT=... DISTRAY_FLAGS="--spp 1024" sbatch slurm/render-tcp.sbatch
# Example: 4 nodes, one 32-thread worker per node:
#            sbatch -N 4 --ntasks-per-node=1 --cpus-per-task=32 --time=12:00:00 \
#              slurm/render-tcp.sbatch scenes/area_sphere.toml area_sphere.exr --spp 1024
#
# Arguments and variables are those of slurm/render.sbatch (SCENE, OUTPUT, CAMERA,
# DISTRAY_FLAGS, DISTRAY, CHECKPOINT_EVERY), plus:
#   PORT     the server's TCP port [default: 7000 + the job id modulo 1000]
#   WORKERS  workers to wait for before the first task [default: $SLURM_NTASKS]
#   TOKEN_FILE  the shared secret of server and workers [default: a fresh random one per run,
#            .distray-token-JOBID in the submit directory, readable by you only, removed at
#            the end; the submit directory must be on a file system every node sees]
# The server listens on all of the first node's addresses, so it requires a token: workers
# prove they hold it (HMAC challenge-response), and it never crosses the network. Server and
# workers read only files inside the submit directory.
#
# Time limits work as in slurm/render.sbatch: SIGUSR1 (`--signal=B:USR1@120`) makes the server
# write OUTPUT.ckpt and stop, its workers are told to quit, and the job is requeued to resume.
#SBATCH --job-name=distray-tcp
#SBATCH --signal=B:USR1@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=distray-tcp-%j.log
set -uo pipefail
cd "${SLURM_SUBMIT_DIR:-$PWD}"

SCENE=${1:-${SCENE:-}}
OUTPUT=${2:-${OUTPUT:-}}
if [ -z "$SCENE" ] || [ -z "$OUTPUT" ]; then
  echo "render-tcp.sbatch: give SCENE and OUTPUT as arguments or variables" >&2
  exit 2
fi
shift $(($# < 2 ? $# : 2))
# shellcheck disable=SC2206 # word-splitting DISTRAY_FLAGS is the point
FLAGS=(${DISTRAY_FLAGS:-} "$@")
[ -n "${CAMERA:-}" ] && FLAGS+=(--camera "$CAMERA")
DISTRAY=${DISTRAY:-$PWD/target/release/distray}
CKPT="$OUTPUT.ckpt"
RESUME=()
if [ -f "$CKPT" ]; then
  echo "render-tcp.sbatch: resuming from $CKPT (restart ${SLURM_RESTART_COUNT:-0})"
  RESUME=(--resume "$CKPT")
fi
PORT=${PORT:-$((7000 + ${SLURM_JOB_ID:-0} % 1000))}
if [ -z "${TOKEN_FILE:-}" ]; then
  TOKEN_FILE="$PWD/.distray-token-${SLURM_JOB_ID:-$$}"
  (umask 077 && od -An -tx1 -N32 /dev/urandom | tr -d ' \n' >"$TOKEN_FILE")
  trap 'rm -f "$TOKEN_FILE"' EXIT
fi
HOST=$(hostname -s)
NTASKS=${SLURM_NTASKS:-1}

"$DISTRAY" serve "$SCENE" -o "$OUTPUT" --quiet --listen "0.0.0.0:$PORT" \
  --wait-workers "${WORKERS:-$NTASKS}" --checkpoint "$CKPT" --token-file "$TOKEN_FILE" \
  --checkpoint-every "${CHECKPOINT_EVERY:-60}" "${FLAGS[@]}" "${RESUME[@]}" &
SERVER=$!
# Workers retry until the server listens; they quit when it says so.
srun --ntasks="$NTASKS" "$DISTRAY" work --connect "$HOST:$PORT" --retry 60 \
  --token-file "$TOKEN_FILE" &
WORKERS_STEP=$!
SIGNALLED=0
trap 'SIGNALLED=1; echo "render-tcp.sbatch: SIGUSR1: checkpointing"; kill -USR1 "$SERVER" 2>/dev/null' USR1
while true; do
  wait "$SERVER"
  RC=$?
  kill -0 "$SERVER" 2>/dev/null || break
done
# The server has told its workers to quit; give the step a moment, then end it.
for _ in $(seq 50); do
  kill -0 "$WORKERS_STEP" 2>/dev/null || break
  sleep 0.2
done
kill "$WORKERS_STEP" 2>/dev/null
wait "$WORKERS_STEP" 2>/dev/null

if [ "$RC" -ne 0 ] && [ -f "$CKPT" ] && { [ "$SIGNALLED" -eq 1 ] || [ "$RC" -eq 3 ]; }; then
  echo "render-tcp.sbatch: checkpoint $CKPT written; requeueing job $SLURM_JOB_ID"
  scontrol requeue "$SLURM_JOB_ID"
  exit 0
fi
exit "$RC"
