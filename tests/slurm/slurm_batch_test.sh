#!/usr/bin/env bash
# `bodyshape batch --slurm --submit` on a real single-node Slurm cluster that this script starts
# and stops itself: a temporary slurm.conf (this host the only node, the current user as
# SlurmUser, every state, spool, log, pid and socket file under one temporary folder), munged
# with a generated key, slurmctld and slurmd. A 3-fit manifest of small generated scans (the
# proxy topology, 20 mm voxels, a model trained on 8 subjects × 3 postures, as the batch tests'
# fixtures) is submitted, the array and summary jobs are waited for, and the summary must list
# 3 done fits. The input and output folders have a space in their names (and the output a '%'),
# so the quoting of the generated scripts goes through sbatch itself.
#
#   slurm_batch_test.sh BODYSHAPE [ASSETS]
#
# BODYSHAPE: the built CLI. ASSETS: the MakeHuman assets (default $BODYSHAPE_ASSETS, else
# ../shared/makehuman beside the source tree, as the other tests).
# Exit status: 0 passed, 1 failed, 77 skipped because Slurm cannot run here (not installed, or
# the daemons or a trivial job cannot start); the reason is printed. CTest registers it with
# SKIP_RETURN_CODE 77 (CMakeLists.txt). KEEP_SLURM_TEST=1 keeps the temporary folder.
set -euo pipefail

BODYSHAPE=${1:?usage: slurm_batch_test.sh BODYSHAPE [ASSETS]}
SRC=$(cd "$(dirname "$0")/../.." && pwd)
ASSETS=${2:-${BODYSHAPE_ASSETS:-$SRC/../shared/makehuman}}
DEADLINE=240  # seconds for the jobs, well inside the CTest timeout

say() { echo "slurm_batch_test: $*"; }
skip() {
  say "SKIPPED: $*"
  exit 77
}
fail() {
  say "FAILED: $*"
  if declare -F show_logs >/dev/null; then show_logs; fi
  exit 1
}

for tool in munged munge unmunge slurmctld slurmd sbatch squeue sinfo scontrol scancel; do
  command -v "$tool" >/dev/null ||
    skip "$tool is not installed (Debian: slurm-wlm, which scripts/install-deps.sh installs)"
done
[ -x "$BODYSHAPE" ] || fail "$BODYSHAPE is not an executable"

# A job of an enclosing Slurm allocation must not leak into this cluster's commands.
while read -r v; do unset "$v"; done < <(compgen -e | grep '^SLURM_' || true)

T=$(mktemp -d "${TMPDIR:-/tmp}/bodyshape-slurm.XXXXXX")
# munged wants every folder above its socket searchable by all.
chmod 755 "$T"
mkdir -p "$T/munge" "$T/run" "$T/state" "$T/spool" "$T/log"
chmod 700 "$T/munge"
chmod 755 "$T/run"
SOCKET=$T/run/munge.socket
export SLURM_CONF=$T/slurm.conf
JOBS=()  # submitted job ids, cancelled on the way out

show_logs() {
  for f in "$T"/log/*.log "$T/munge/munged.log" "${OUT:-/nonexistent}"/logs/*; do
    [ -f "$f" ] || continue
    echo "----- $f (last lines)"
    tail -n 25 "$f"
  done
}

# Stops what this script started, by the pids it recorded; always runs.
cleanup() {
  set +e
  if [ ${#JOBS[@]} -gt 0 ] && [ -f "$T/run/slurmctld.pid" ]; then scancel "${JOBS[@]}" 2>/dev/null; fi
  [ -f "$T/run/slurmctld.pid" ] && scontrol shutdown >/dev/null 2>&1
  for name in slurmd slurmctld; do
    pidfile=$T/run/$name.pid
    [ -f "$pidfile" ] || continue
    pid=$(cat "$pidfile")
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    kill -0 "$pid" 2>/dev/null && kill "$pid"
  done
  if [ -f "$T/run/munged.pid" ]; then
    pid=$(cat "$T/run/munged.pid")
    kill "$pid" 2>/dev/null
    for _ in $(seq 25); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
  fi
  if [ "${KEEP_SLURM_TEST:-0}" = "1" ]; then say "kept $T"; else rm -rf "$T"; fi
}
trap cleanup EXIT

# --- munge, with a key of its own. ---
head -c 1024 /dev/urandom >"$T/munge/munge.key"
chmod 600 "$T/munge/munge.key"
if ! munged --socket="$SOCKET" --key-file="$T/munge/munge.key" --pid-file="$T/run/munged.pid" \
  --log-file="$T/munge/munged.log" --seed-file="$T/munge/munged.seed" 2>"$T/munge/start.err"; then
  skip "munged cannot start here: $(tail -n 3 "$T/munge/start.err" | tr '\n' ' ')"
fi
munge -n -S "$SOCKET" | unmunge -S "$SOCKET" >/dev/null ||
  skip "munge cannot encode and decode a credential with its own daemon"

# --- slurm.conf: one node, this host at 127.0.0.1, free ports. ---
port_free() { ! (echo >"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
pick_port() {
  local p
  for _ in $(seq 50); do
    p=$((20000 + RANDOM % 20000))
    if port_free "$p" && port_free "$((p + 1))"; then
      echo "$p"
      return
    fi
  done
  return 1
}
PORT=$(pick_port) || skip "found no free TCP port pair for slurmctld and slurmd"
NODE=$(hostname -s 2>/dev/null || hostname)
# The node's hardware as slurmd sees it (CPUs, sockets, cores, threads, memory): a node
# configured with more than it has would be drained.
HARDWARE=$(slurmd -C 2>/dev/null | sed -n 's/^NodeName=[^ ]* //p' | head -n 1)
[ -n "$HARDWARE" ] || HARDWARE="CPUs=$(nproc)"
USER_NAME=$(id -un)
cat >"$SLURM_CONF" <<EOF
ClusterName=bodyshapetest
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=$USER_NAME
SlurmdUser=$USER_NAME
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/run/slurmctld.pid
SlurmdPidFile=$T/run/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=600
KillWait=5
SlurmctldDebug=info
SlurmdDebug=info
NodeName=$NODE NodeAddr=127.0.0.1 $HARDWARE State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -f "$SLURM_CONF" 2>"$T/log/slurmctld.err" ||
  skip "slurmctld cannot start here: $(tail -n 3 "$T/log/slurmctld.err" "$T/log/slurmctld.log" 2>/dev/null | tr '\n' ' ')"
slurmd -f "$SLURM_CONF" -N "$NODE" 2>"$T/log/slurmd.err" ||
  skip "slurmd cannot start here: $(tail -n 3 "$T/log/slurmd.err" "$T/log/slurmd.log" 2>/dev/null | tr '\n' ' ')"

state=""
for _ in $(seq 60); do
  state=$(sinfo -h -N -n "$NODE" -o %T 2>/dev/null | head -n 1 || true)
  [ "$state" = "idle" ] && break
  sleep 1
done
[ "$state" = "idle" ] || skip "the node did not become idle in 60 s (state '${state:-none}'; $(sinfo -h -R 2>/dev/null | tr '\n' ' ')$(tail -n 2 "$T/log/slurmd.log" 2>/dev/null | tr '\n' ' '))"
say "single-node cluster up: node $NODE ($HARDWARE), ports $PORT-$((PORT + 1))"

# Waits until none of the jobs $1 (comma-separated) is pending or running; 1 after the deadline.
wait_for_jobs() {
  local start=$SECONDS
  while [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; do
    [ $((SECONDS - start)) -lt "$2" ] || return 1
    sleep 1
  done
}
# The states of the job $1 (every task of an array), one per line.
job_states() { scontrol -o show job "$1" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c; }

# A trivial job first: if this cluster cannot run one, the environment is at fault, not bodyshape.
PROBE=$(sbatch --parsable --output="$T/log/probe-%j.out" --wrap true 2>&1) ||
  skip "sbatch refuses a trivial job: $PROBE"
PROBE=${PROBE%%;*}
JOBS=("$PROBE")
wait_for_jobs "$PROBE" 60 || skip "a trivial job did not finish in 60 s: $(job_states "$PROBE" | tr '\n' ' ')"
job_states "$PROBE" | grep -q "JobState=COMPLETED" ||
  skip "a trivial job did not complete here: $(job_states "$PROBE" | tr '\n' ' ')$(tail -n 3 "$T/log/slurmd.log" | tr '\n' ' ')"

# --- The inputs: a small model and three subjects' scans. ---
IN="$T/in put"
OUT="$T/batch out 50%"
mkdir -p "$IN"
run() { OMP_WAIT_POLICY=passive "$BODYSHAPE" -q "$@" >>"$T/log/inputs.log" 2>&1 || fail "bodyshape $* failed: $(tail -n 5 "$T/log/inputs.log")"; }
run synth database --out "$IN/db" --subjects 8 --postures 3 --seed 11 \
  --resolution proxy:female1605 --assets "$ASSETS"
run train --database "$IN/db" --out "$IN/model.npz" --assets "$ASSETS"
echo "id,mode,scans,landmarks,model" >"$IN/fits.csv"
for k in 1 2 3; do
  run synth scan --out "$IN/subject$k" --postures 1 --voxel 0.02 --seed $((916 + k)) \
    --resolution proxy:female1605 --assets "$ASSETS"
  echo "person-$k,postures,subject$k/scans/*.ply,subject$k/truth/landmarks.json,model.npz" \
    >>"$IN/fits.csv"
done
say "inputs ready: $(grep -c . "$IN/fits.csv") lines in the manifest"

# --- The batch as a Slurm array. ---
SUBMIT_LOG=$T/log/submit.log
"$BODYSHAPE" batch "$IN/fits.csv" --out "$OUT" --slurm --submit --slurm-concurrency 2 \
  --slurm-option time=00:05:00 >"$SUBMIT_LOG" 2>&1 || fail "batch --slurm --submit failed: $(cat "$SUBMIT_LOG")"
cat "$SUBMIT_LOG"
ids=$(sed -n 's/^slurm: array job \([0-9]*\), summary job \([0-9]*\)$/\1 \2/p' "$SUBMIT_LOG")
read -r ARRAY SUMMARY <<<"$ids"
[ -n "${SUMMARY:-}" ] || fail "no job ids in the output of batch --slurm --submit"
JOBS+=("$ARRAY" "$SUMMARY")
grep -q -- "--array=0-2%2" "$OUT/slurm/array.sbatch" || fail "the array is not 0-2%2"
wait_for_jobs "$ARRAY,$SUMMARY" "$DEADLINE" || fail "the jobs did not end in $DEADLINE s: $(squeue -j "$ARRAY,$SUMMARY")"
say "array job $ARRAY: $(job_states "$ARRAY" | tr '\n' ' ')"
say "summary job $SUMMARY: $(job_states "$SUMMARY" | tr '\n' ' ')"

# --- What it left. ---
completed=$(scontrol -o show job "$ARRAY" | grep -c 'JobState=COMPLETED' || true)
[ "$completed" -eq 3 ] || fail "$completed of the 3 array tasks completed"
job_states "$SUMMARY" | grep -q "JobState=COMPLETED" || fail "the summary job did not complete"
for k in 0 1 2; do
  [ -s "$OUT/logs/fit-${ARRAY}_$k.out" ] || fail "no log $OUT/logs/fit-${ARRAY}_$k.out"
  grep -q "person-$((k + 1)): done" "$OUT/logs/fit-${ARRAY}_$k.out" ||
    fail "task $k's log does not say its fit is done"
done
[ -s "$OUT/logs/summary-$SUMMARY.out" ] || fail "no log of the summary job"
[ -f "$OUT/summary.csv" ] || fail "no $OUT/summary.csv"
cat "$OUT/summary.csv"
done_rows=$(awk -F, 'NR > 1 && $3 == "done"' "$OUT/summary.csv" | wc -l)
all_rows=$(awk 'NR > 1' "$OUT/summary.csv" | wc -l)
if [ "$done_rows" -ne 3 ] || [ "$all_rows" -ne 3 ]; then
  fail "summary.csv lists $done_rows done fits of $all_rows rows, not 3 of 3"
fi
grep -q '"done": 3' "$OUT/summary.json" || fail "summary.json does not count 3 done fits"
for k in 1 2 3; do
  [ -f "$OUT/person-$k/result.json" ] || fail "no $OUT/person-$k/result.json"
done
say "PASSED: 3 fits done by the array, summary written by job $SUMMARY"
