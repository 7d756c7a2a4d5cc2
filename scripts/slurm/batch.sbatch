#!/bin/bash
# SPDX-License-Identifier: BSD-3-Clause
# `spherecal batch` as a Slurm job array (docs/batch.md, "Slurm job array"): array task K
# calibrates shard K/SHARDS of the archive; run with --merge (outside the array) it merges the
# shard summaries into OUT/summary.csv. scripts/slurm/submit submits both, the merge after
# the array. tests/slurm/slurm_array_test.sh runs this file on a one-node cluster.
#
# Environment (sbatch exports the submitter's), defaults in brackets:
#   SPHERECAL  the spherecal binary, the same path on every node  [spherecal, from PATH]
#   ARCHIVE    the archive, batch's ROOT, on a shared file system [/data/archive]
#   OUT        results and summaries, shared                      [/data/out]
#   SHARDS     the number of shards; must equal the array size    [16]
#
#SBATCH --job-name=spherecal-batch
#SBATCH --array=1-16
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=logs/batch-%a.log
spherecal=${SPHERECAL:-spherecal}
archive=${ARCHIVE:-/data/archive}
out=${OUT:-/data/out}
shards=${SHARDS:-16}

if [ "${1:-}" = --merge ]; then
  # Every shard's summary is named, so a missing one is an error (exit 2), not a short merge.
  summaries=()
  for ((k = 1; k <= shards; k++)); do summaries+=("$out/summary.shard-$k-of-$shards.csv"); done
  exec "$spherecal" batch --merge "${summaries[@]}" -o "$out"
fi
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "batch.sbatch: not an array task (submit with scripts/slurm/submit or sbatch --array)" >&2
  exit 2
fi

# Preemption, timeout, `scancel` and `scontrol requeue` send SIGTERM to this shell and to
# batch: batch finishes the datasets in flight, writes its shard summary and exits 143; the
# requeued task skips what is done. The trap keeps this shell waiting for batch (an
# untrapped SIGTERM would end the shell at once, and Slurm would then kill batch mid-dataset).
trap 'echo "batch.sbatch: SIGTERM: batch finishes the datasets in flight" >&2' TERM
"$spherecal" batch "$archive" -o "$out" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$SLURM_ARRAY_TASK_ID/$shards"
rc=$?
# 3 = some dataset failed: recorded in the summary, not a reason to fail the task.
[ "$rc" -eq 3 ] && exit 0
exit "$rc"
