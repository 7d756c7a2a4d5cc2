#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# scripts/slurm/batch.sbatch (docs/batch.md, "Slurm job array") on a real Slurm: a one-node
# cluster on localhost (Debian's slurm-wlm and munge), configured and started here in a
# temporary directory, stopped at exit whatever happens.
#  1. The array's shards, merged, give the summary and the result files of one
#     single-machine `spherecal batch` (apart from elapsed_s).
#  2. Preemption: one task is requeued while running (`scontrol requeuehold`: Slurm sends it
#     SIGTERM, then puts it back in the queue), then released. At the end nothing is lost
#     (summary and results equal the single run's) and nothing is done twice (the results
#     the first attempt wrote are untouched, the second attempt skips exactly those).
# Usage: tests/slurm/slurm_array_test.sh SPHERECAL_BINARY
# Exit: 0 passed, 1 failed, 77 skipped (Slurm or munge cannot run here; the reason is
# printed). ctest registers 77 as SKIP_RETURN_CODE.
set -uo pipefail
readonly kSkip=77
bin=$(realpath "${1:?usage: slurm_array_test.sh SPHERECAL_BINARY}")
repo=$(cd "$(dirname "$0")/../.." && pwd)
submit=$repo/scripts/slurm/submit
shards=3

skip() { echo "SKIPPED: $*"; exit "$kSkip"; }
fail() { echo "FAILED: $*"; show_logs; exit 1; }
show_logs() {
  for f in "$tmp"/slurmctld.log "$tmp"/slurmd.log "$tmp"/munged.log "$tmp"/work/logs*/*.log; do
    [ -f "$f" ] && { echo "--- $f (tail)"; tail -n 15 "$f"; }
  done
}

for c in munged slurmctld slurmd sbatch squeue scontrol scancel python3; do
  command -v "$c" >/dev/null 2>&1 || skip "$c not found (scripts/install-deps installs slurm-wlm and munge)"
done
[ "$(id -u)" -eq 0 ] || skip "needs root: slurmd runs jobs as the submitting user via setuid (uid $(id -u))"

tmp=$(mktemp -d /tmp/spherecal-slurm.XXXXXX)
pids=()
cleanup() {
  if [ -n "${SLURM_CONF:-}" ] && [ -f "$tmp/slurmctld.pid" ]; then
    scancel --quiet --user=root --partition=spherecal 2>/dev/null
    for _ in $(seq 50); do [ -z "$(squeue -h -p spherecal 2>/dev/null)" ] && break; sleep 0.1; done
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    kill -TERM "${pids[i]}" 2>/dev/null
    for _ in $(seq 50); do kill -0 "${pids[i]}" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "${pids[i]}" 2>/dev/null
  done
  wait 2>/dev/null
  if [ -n "${KEEP:-}" ]; then echo "kept $tmp (KEEP set)"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
trap 'exit 1' INT TERM

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# --- munge: its own key and socket.
# munged wants its socket directory searchable by all, its key readable by itself only.
chmod 755 "$tmp" && mkdir -p "$tmp/munge" && chmod 755 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none && chmod 400 "$tmp/munge/munge.key"
socket=$tmp/munge/munge.socket
munged --foreground --key-file="$tmp/munge/munge.key" --socket="$socket" \
  --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
  --log-file="$tmp/munged.log" >>"$tmp/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$socket" ] && break; kill -0 "${pids[-1]}" 2>/dev/null || break; sleep 0.1; done
[ -S "$socket" ] || skip "munged did not start: $(tail -n 3 "$tmp/munged.log" | tr '\n' ' ')"

# --- Slurm: one node, this host, 2 CPUs.
host=$(hostname -s)
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/work"
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<CONF
ClusterName=spherecal-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
PreemptType=preempt/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SwitchType=switch/none
ReturnToService=2
SlurmdParameters=config_overrides
KillWait=30
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 RealMemory=500 State=UNKNOWN
PartitionName=spherecal Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -D -i -f "$SLURM_CONF" >>"$tmp/slurmctld.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >>"$tmp/slurmd.log" 2>&1 &
pids+=($!)
state=
for _ in $(seq 150); do
  state=$(sinfo -h -p spherecal -o %t 2>/dev/null)
  [ "$state" = idle ] && break
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null || break 2; done
  sleep 0.2
done
[ "$state" = idle ] || skip "Slurm did not start (node state '${state:-none}'): $(grep -hiE 'error|fatal' "$tmp"/slurm*.log | tail -n 3 | tr '\n' ' ')"
echo "slurm: one-node cluster up ($host, 2 CPUs)"

# --- The archive: 12 simulated datasets of 100 profiles (about 0.3 s of batch each).
cd "$tmp/work" || fail "no work dir"
for preset in paper clean hard eye-in-hand; do
  for seed in 1 2 3; do
    "$bin" simulate --preset "$preset" --seed "$seed" --calibrate 97 --verify 3 --quiet \
      -o "archive/$preset/seed$seed" >/dev/null || fail "simulate $preset $seed"
  done
done
n=12
# One single-machine run: the reference (from the same folder: results record the manifest
# path as given).
"$bin" batch archive -o single --jobs 1 --quiet >/dev/null
rc=$?
[ "$rc" -eq 0 ] || [ "$rc" -eq 3 ] || fail "single batch exited $rc"

# A summary without its elapsed_s column (the last one, the one that differs between runs),
# and with a resumed dataset's `skipped,up to date` read as the `ok,` of a first run (the
# figures are read back from the result).
normalised() { sed -e 's/,[^,]*$//' -e 's/^\([^,]*\),skipped,up to date,/\1,ok,,/' "$1"; }
results() { (cd "$1" && find . -name '*.result.yaml' | sort); }
same_as_single() {  # same_as_single OUT
  local out=$1 f
  [ -f "$out/summary.csv" ] || fail "$out/summary.csv missing"
  [ "$(($(wc -l <"$out/summary.csv") - 1))" -eq "$n" ] || fail "$out/summary.csv: not $n rows"
  diff <(normalised "$out/summary.csv") <(normalised single/summary.csv) ||
    fail "$out/summary.csv differs from the single run's"
  diff <(results "$out") <(results single) || fail "$out: not the result files of the single run"
  for f in $(results single); do cmp -s "$out/$f" "single/$f" || fail "$out/$f differs"; done
}
job_state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n 1 | cut -d= -f2; }
wait_done() {  # wait_done JOB SECONDS: until the job has ended; fails unless COMPLETED
  local s
  for _ in $(seq $(($2 * 5))); do
    s=$(job_state "$1")
    case $s in COMPLETED) return 0 ;; FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY) fail "job $1 $s" ;; esac
    sleep 0.2
  done
  fail "job $1 not done after $2 s (state ${s:-unknown})"
}
t0=$SECONDS

# --- 1. The array, merged, equals the single run.
read -r array merge < <(SPHERECAL=$bin ARCHIVE=archive OUT=out SHARDS=$shards LOGS=logs1 \
  "$submit" --cpus-per-task=1) || fail "submit"
wait_done "$merge" 60
for ((k = 1; k <= shards; k++)); do
  [ "$(job_state "${array}_$k")" = COMPLETED ] || fail "task $k: $(job_state "${array}_$k")"
done
same_as_single out
rows=0
for ((k = 1; k <= shards; k++)); do
  rows=$((rows + $(grep -c '' "out/summary.shard-$k-of-$shards.csv") - 1))
done
[ "$rows" -eq "$n" ] || fail "the shard summaries hold $rows rows, expected $n (each dataset once)"
echo "1. array of $shards tasks + merge: summary and $(results single | wc -l) results equal the single run's ($((SECONDS - t0)) s)"

# --- 2. Preemption and requeue. The task of the largest shard is requeued while it runs,
# after its first result: Slurm sends it SIGTERM, batch finishes the dataset in flight,
# writes the shard summary and exits 143. The task is held (requeuehold) so that what the
# first attempt did can be recorded, then released: the second attempt must skip exactly
# that and do the rest.
t0=$SECONDS
k=1
for ((j = 2; j <= shards; j++)); do
  [ "$(grep -c '' "out/summary.shard-$j-of-$shards.csv")" -gt "$(grep -c '' "out/summary.shard-$k-of-$shards.csv")" ] && k=$j
done
mine=$(tail -n +2 "out/summary.shard-$k-of-$shards.csv" | cut -d, -f1 | sort)
size=$(echo "$mine" | grep -c '')
[ "$size" -ge 3 ] || fail "shard $k has $size datasets: too few to preempt one mid-way"
read -r array merge < <(SPHERECAL=$bin ARCHIVE=archive OUT=out2 SHARDS=$shards LOGS=logs2 \
  "$submit" --cpus-per-task=1) || fail "submit"
task=${array}_$k
log=logs2/batch-$k.log
done_of_mine() { (cd out2 2>/dev/null && for d in $mine; do [ -f "${d%.yaml}.result.yaml" ] && echo "$d"; done); }
for _ in $(seq 1200); do [ -n "$(done_of_mine)" ] && break; sleep 0.05; done
[ -n "$(done_of_mine)" ] || fail "task $task wrote no result within 60 s"
scontrol requeuehold "$task" || fail "scontrol requeuehold $task"
for _ in $(seq 300); do grep -q 'interrupted by SIGTERM' "$log" 2>/dev/null && break; sleep 0.1; done
grep -q 'interrupted by SIGTERM' "$log" ||
  fail "task $task: no 'interrupted by SIGTERM' in $log (finished before the signal, or killed)"
for _ in $(seq 100); do [ "$(job_state "$task")" = PENDING ] && break; sleep 0.1; done
[ "$(job_state "$task")" = PENDING ] || fail "task $task not back in the queue: $(job_state "$task")"
[ "$(job_state "$merge")" = PENDING ] || fail "the merge did not wait for the requeued task: $(job_state "$merge")"
first=$(done_of_mine)
nfirst=$(echo "$first" | grep -c '')
[ "$nfirst" -lt "$size" ] || fail "task $task had finished all $size datasets before SIGTERM: nothing to resume"
grep -q "^batch: $size datasets: $nfirst ok, 0 failed, 0 skipped, $((size - nfirst)) not started (interrupted by SIGTERM)" "$log" ||
  fail "$log: the first attempt's counts do not match its $nfirst results"
# What the first attempt wrote: each result's inode and mtime (a rewrite changes both).
stamps() { (cd out2 && for d in $first; do stat -c '%i %y %n' "${d%.yaml}.result.yaml"; done); }
before=$(stamps)
grep -q 'batch.sbatch: SIGTERM' "$log" || fail "$log: the script's SIGTERM trap did not run"
scontrol release "$task" || fail "scontrol release $task"
scontrol update JobId="$task" StartTime=now >/dev/null 2>&1  # a requeued job may get a later begin time
wait_done "$merge" 90
[ "$(job_state "$task")" = COMPLETED ] || fail "task $task: $(job_state "$task")"
same_as_single out2
[ "$(stamps)" = "$before" ] || fail "results of the first attempt were rewritten"$'\n'"$before"$'\n'"$(stamps)"
# The second attempt: skipped exactly the first attempt's datasets, calibrated the others.
summary=out2/summary.shard-$k-of-$shards.csv
[ "$(grep ',skipped,' "$summary" | cut -d, -f1 | sort)" = "$first" ] ||
  fail "$summary: the skipped rows are not the datasets of the first attempt"
[ "$(grep -c ',ok,' "$summary")" -eq $((size - nfirst)) ] ||
  fail "$summary: expected $((size - nfirst)) ok rows"
[ "$(grep -c '^batch: [0-9]* datasets:' "$log")" -eq 2 ] || fail "$log: expected two attempts"
grep -q "^batch: $((size - nfirst)) datasets: $((size - nfirst)) ok, 0 failed, $nfirst skipped\|^batch: $size datasets: $((size - nfirst)) ok, 0 failed, $nfirst skipped" "$log" ||
  fail "$log: the second attempt's counts are not $((size - nfirst)) ok + $nfirst skipped"
echo "2. task $k requeued by SIGTERM after $nfirst of $size datasets, released: the second attempt did the other $((size - nfirst)), rewrote none; summary and results equal the single run's ($((SECONDS - t0)) s)"
echo "PASSED"
