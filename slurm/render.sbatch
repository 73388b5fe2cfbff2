#!/usr/bin/env bash
# slurm/render.sbatch: a distray render over MPI inside a SLURM allocation, one that survives
# its time limit (checkpoint, requeue, resume) and writes its image to $SLURM_SUBMIT_DIR.
#
# Usage:   sbatch [SBATCH OPTIONS] slurm/render.sbatch SCENE OUTPUT [RENDER FLAGS...]
#    or:   SCENE=... OUTPUT=... DISTRAY_FLAGS="--spp 1024" sbatch slurm/render.sbatch
# Example: 4 nodes of 32 cores, one rendering rank per node with 32 threads, plus rank 0 (the
#          server, which needs almost no CPU) sharing the first node:
#            sbatch -N 4 -n 5 --overcommit --cpus-per-task=32 --time=12:00:00 \
#              slurm/render.sbatch scenes/area_sphere.toml area_sphere.exr --spp 1024
#          One rank per socket instead: -n $((2 * NODES + 1)) --cpus-per-task=16.
#
# Arguments or variables:
#   SCENE          the scene file (relative to the submit directory)
#   OUTPUT         the image (.exr or .png); relative paths are in $SLURM_SUBMIT_DIR
#   CAMERA         optional camera file (--camera)
#   DISTRAY_FLAGS  extra render flags, word-split (arguments after OUTPUT are used as-is)
# Variables:
#   DISTRAY           the binary [default: target/release/distray in the submit directory,
#                     built with `cargo build --release --features mpi`]
#   LAUNCHER          srun (default: `srun --mpi=$SRUN_MPI`) or mpirun (OpenMPI's, which
#                     reads the allocation itself)
#   SRUN_MPI          srun's MPI plugin [default: pmix]
#   CHECKPOINT_EVERY  seconds between checkpoints [default: 60]
#
# Time limits. `--signal=B:USR1@120` sends SIGUSR1 to this script 120 s before the limit. The
# script passes it on to the job step (srun and mpirun forward SIGUSR1 to every rank); rank 0
# writes OUTPUT.ckpt and every rank exits. The script then requeues the job
# (`scontrol requeue`), and the requeued run finds OUTPUT.ckpt and resumes with --resume. The
# final image is byte-identical to an uninterrupted render. Every SIGUSR1 before the limit
# (e.g. `scancel --batch --signal=USR1 JOBID`) does the same.
#SBATCH --job-name=distray
#SBATCH --signal=B:USR1@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=distray-%j.log
set -uo pipefail
cd "${SLURM_SUBMIT_DIR:-$PWD}"

SCENE=${1:-${SCENE:-}}
OUTPUT=${2:-${OUTPUT:-}}
if [ -z "$SCENE" ] || [ -z "$OUTPUT" ]; then
  echo "render.sbatch: give SCENE and OUTPUT as arguments or variables" >&2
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
  echo "render.sbatch: resuming from $CKPT (restart ${SLURM_RESTART_COUNT:-0})"
  RESUME=(--resume "$CKPT")
fi

case "${LAUNCHER:-srun}" in
srun) LAUNCH=(srun --mpi="${SRUN_MPI:-pmix}" --kill-on-bad-exit=1) ;;
mpirun) LAUNCH=(mpirun) ;;
*)
  echo "render.sbatch: LAUNCHER must be srun or mpirun, not $LAUNCHER" >&2
  exit 2
  ;;
esac

"${LAUNCH[@]}" "$DISTRAY" render "$SCENE" -o "$OUTPUT" --quiet --checkpoint "$CKPT" \
  --checkpoint-every "${CHECKPOINT_EVERY:-60}" "${FLAGS[@]}" "${RESUME[@]}" &
STEP=$!

# The pid of rank 0 (the server) on this node: the distray of this job whose MPI rank is 0.
# The signal goes to it alone; launchers do not all forward SIGUSR1 to their ranks.
# A binary replaced on disk while the job runs (a rebuild) shows as "PATH (deleted)".
rank0_pid() {
  local p env rank exe x
  exe=$(readlink -f "$DISTRAY")
  for p in /proc/[0-9]*; do
    x=$(readlink "$p/exe" 2>/dev/null) || continue
    [ "$x" = "$exe" ] || [ "$x" = "$exe (deleted)" ] || continue
    env=$(tr '\0' '\n' <"$p/environ" 2>/dev/null) || continue
    grep -qx "SLURM_JOB_ID=${SLURM_JOB_ID:-}" <<<"$env" || continue
    rank=$(grep -m1 -E '^(OMPI_COMM_WORLD_RANK|PMIX_RANK)=' <<<"$env" | cut -d= -f2)
    [ -n "$rank" ] || rank=$(grep -m1 '^SLURM_PROCID=' <<<"$env" | cut -d= -f2)
    if [ "$rank" = 0 ]; then
      echo "${p#/proc/}"
      # An explicit status: in a trap handler a bare `return` gives the status from before
      # the trap (wait's 138), not the echo's.
      return 0
    fi
  done
  return 1
}
SIGNALLED=0
on_usr1() {
  SIGNALLED=1
  local pid tries=0
  # Look again for a few seconds: a loaded node may be slow to show the rank in /proc.
  until pid=$(rank0_pid) || [ $((tries += 1)) -gt 10 ]; do
    sleep 0.2
  done
  echo "render.sbatch: SIGUSR1: asking rank 0 (pid ${pid:-not found}) to checkpoint"
  if [ -n "$pid" ]; then
    kill -USR1 "$pid" 2>/dev/null
  else
    kill -USR1 "$STEP" 2>/dev/null
  fi
}
trap on_usr1 USR1
# `wait` returns when a trapped signal arrives: wait again until the step is gone.
while true; do
  wait "$STEP"
  RC=$?
  kill -0 "$STEP" 2>/dev/null || break
done

if [ "$RC" -ne 0 ] && [ -f "$CKPT" ] && { [ "$SIGNALLED" -eq 1 ] || [ "$RC" -eq 3 ]; }; then
  echo "render.sbatch: checkpoint $CKPT written; requeueing job $SLURM_JOB_ID"
  scontrol requeue "$SLURM_JOB_ID"
  exit 0
fi
exit "$RC"
