#!/usr/bin/env bash
# Tests slurm/render.sbatch and slurm/render-tcp.sbatch on a real SLURM: a one-node cluster
# on localhost from Debian's packages (slurm-wlm, munge), started here and torn down by pid on
# exit, even on failure.
#
# 1. `sbatch slurm/render.sbatch` a small Cornell render (3 ranks, srun --mpi=pmix), waits for
#    it (bounded) and compares the image byte for byte with a local render; then the same
#    with LAUNCHER=mpirun, and scenes/cornell.gltf (a glTF file) with srun.
# 2. Submits a longer render, sends its batch script SIGUSR1 (`scancel --batch
#    --signal=USR1`) once a checkpoint exists, and checks that the job checkpointed, was
#    requeued, resumed, and wrote the same bytes as a local render.
# 3. The TCP variant (slurm/render-tcp.sbatch, 2 workers) gives the same image.
#
# Needs root (it installs packages and runs the daemons). Installs slurm-wlm and munge with
# apt-get when they are missing. Uses target/$PROFILE/distray built with --features
# $FEATURES (builds it if needed; defaults: PROFILE=release, FEATURES=mpi; scripts/test.sh
# passes the profile and features its tests already built, so nothing is compiled again).
# Usage: scripts/test-slurm.sh        (about a minute on 2 cores once installed)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$PWD
log() { printf '\n== test-slurm: %s\n' "$*" >&2; }
fail() {
  printf 'test-slurm: FAILED: %s\n' "$*" >&2
  exit 1
}

if [ "$(id -u)" -ne 0 ]; then
  fail "needs root: it installs slurm-wlm and munge and runs slurmctld, slurmd and munged"
fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  log "installing slurm-wlm and munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurm-wlm munge >/dev/null
fi
PROFILE=${PROFILE:-release}
FEATURES=${FEATURES:-mpi}
cargo build --profile "$PROFILE" --features "$FEATURES" -q
BIN=$ROOT/target/$PROFILE/distray

T=$(mktemp -d /tmp/distray-slurm.XXXXXX)
PIDS=()
cleanup() {
  local rc=$?
  for f in "$T/slurmd.pid" "$T/slurmctld.pid" /run/munge/distray-test-munged.pid; do
    [ -f "$f" ] && PIDS+=("$(cat "$f")")
  done
  for p in "${PIDS[@]}"; do
    kill "$p" 2>/dev/null || true
  done
  sleep 1
  for p in "${PIDS[@]}"; do
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$rc" -ne 0 ]; then
    for f in "$T"/*.log "$T"/work/*.log; do
      [ -f "$f" ] && { echo "--- $f" >&2; tail -n 30 "$f" >&2; }
    done
  fi
  # Keep the logs of the last run for a look afterwards.
  rm -rf /tmp/distray-slurm-last && mkdir -p /tmp/distray-slurm-last &&
    cp "$T"/*.log "$T"/work/*.log /tmp/distray-slurm-last/ 2>/dev/null
  rm -rf "$T"
  exit "$rc"
}
trap cleanup EXIT

log "munge"
mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
[ -s /etc/munge/munge.key ] || mungekey --create --keyfile /etc/munge/munge.key
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
chmod 0700 /etc/munge
chmod 0400 /etc/munge/munge.key
runuser -u munge -- munged --pid-file=/run/munge/distray-test-munged.pid \
  --socket=/run/munge/munge.socket.2 --force
for _ in $(seq 50); do [ -S /run/munge/munge.socket.2 ] && break; sleep 0.1; done
munge -n | unmunge >/dev/null || fail "munge does not work"

log "slurmctld and slurmd ($T)"
HOST=$(hostname -s)
mkdir -p "$T/state" "$T/spool" "$T/work"
CONF=$T/slurm.conf
cat >"$CONF" <<EOF
ClusterName=distraytest
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# A requeued job may start again only once its old credential expires (default 120 s).
AuthInfo=cred_expire=5
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
SlurmctldPort=6917
SlurmdPort=6918
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
MailProg=/bin/true
NodeName=$HOST CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
EOF
export SLURM_CONF=$CONF
slurmctld -f "$CONF"
slurmd -f "$CONF"
for _ in $(seq 100); do
  sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed)' && break
  sleep 0.2
done
sinfo -h -o %T | grep -qE '^(idle|mixed)' || fail "the node never became idle: $(sinfo 2>&1)"

# Waits (at most $2 seconds) for job $1 to leave the queue; fails if it did not complete.
wait_job() {
  local id=$1 limit=$2 start=$SECONDS state=
  while [ $((SECONDS - start)) -lt "$limit" ]; do
    state=$(scontrol show job "$id" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2)
    case "$state" in
    COMPLETED) return 0 ;;
    FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE)
      fail "job $id ended $state: $(cat "$T"/work/distray-*"$id".log 2>/dev/null)"
      ;;
    esac
    sleep 0.5
  done
  fail "job $id still $state after $limit s: $(scontrol show job "$id" | grep -oE '(Reason|BeginTime|Restarts)=[^ ]*' | tr '\n' ' ')"
}

W=$T/work
ARGS=(--size 64x64 --spp 64)
"$BIN" render scenes/cornell.toml "${ARGS[@]}" --quiet -o "$W/local.exr" 2>/dev/null

for launcher in srun mpirun; do
  log "1. render.sbatch, 3 ranks with $launcher"
  id=$(LAUNCHER=$launcher DISTRAY=$BIN OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    sbatch --parsable -N 1 -n 3 --overcommit --chdir="$ROOT" --output="$W/distray-%j.log" \
    slurm/render.sbatch scenes/cornell.toml "$W/mpi-$launcher.exr" "${ARGS[@]}" --threads 1)
  wait_job "$id" 120
  cmp "$W/local.exr" "$W/mpi-$launcher.exr" || fail "the $launcher image differs from the local one"
  echo "test-slurm: $launcher image identical to the local render (job $id)"
done

log "1b. render.sbatch of a glTF scene (scenes/cornell.gltf), 3 ranks with srun"
"$BIN" render scenes/cornell.gltf "${ARGS[@]}" --quiet -o "$W/local-gltf.exr" 2>/dev/null
id=$(DISTRAY=$BIN sbatch --parsable -N 1 -n 3 --overcommit --chdir="$ROOT" \
  --output="$W/distray-%j.log" slurm/render.sbatch scenes/cornell.gltf "$W/mpi-gltf.exr" \
  "${ARGS[@]}" --threads 1)
wait_job "$id" 120
cmp "$W/local-gltf.exr" "$W/mpi-gltf.exr" || fail "the glTF image differs from the local one"
echo "test-slurm: glTF image identical to the local render (job $id)"

log "2. checkpoint on SIGUSR1, requeue, resume"
LONG=(--size 96x96 --spp 768)
"$BIN" render scenes/cornell.toml "${LONG[@]}" --quiet -o "$W/local-long.exr" 2>/dev/null
id=$(DISTRAY=$BIN CHECKPOINT_EVERY=1 sbatch --parsable -N 1 -n 3 --overcommit --chdir="$ROOT" \
  --output="$W/distray-%j.log" slurm/render.sbatch scenes/cornell.toml "$W/long.exr" \
  "${LONG[@]}" --threads 1)
start=$SECONDS
until [ -f "$W/long.exr.ckpt" ]; do
  [ $((SECONDS - start)) -lt 120 ] || fail "no checkpoint from job $id"
  sleep 0.2
done
echo "test-slurm: checkpoint seen after $((SECONDS - start)) s; sending SIGUSR1 to job $id"
scancel --batch --signal=USR1 "$id"
wait_job "$id" 120
grep -q "requeueing job $id" "$W/distray-$id.log" || fail "job $id was not requeued: $(cat "$W/distray-$id.log")"
grep -q "resuming from" "$W/distray-$id.log" || fail "job $id did not resume: $(cat "$W/distray-$id.log")"
cmp "$W/local-long.exr" "$W/long.exr" || fail "the resumed image differs from the local one"
[ ! -f "$W/long.exr.ckpt" ] || fail "the checkpoint was not removed after the image was written"
echo "test-slurm: job $id checkpointed, was requeued, resumed, and its image is identical"

log "3. render-tcp.sbatch, 2 workers"
id=$(DISTRAY=$BIN sbatch --parsable -N 1 -n 2 --overcommit --chdir="$ROOT" \
  --output="$W/distray-tcp-%j.log" slurm/render-tcp.sbatch scenes/cornell.toml "$W/tcp.exr" \
  "${ARGS[@]}")
wait_job "$id" 120
cmp "$W/local.exr" "$W/tcp.exr" || fail "the TCP image differs from the local one"
echo "test-slurm: TCP image identical to the local render (job $id)"

log "all SLURM tests passed in $SECONDS s"
