#!/bin/bash
# Submits the table as SHARDS array tasks, then the merge once all of them have succeeded.
# Usage: scripts/slurm/submit.sh SHARDS [table options...]
# e.g.   scripts/slurm/submit.sh 16 --sets authored --seeds 0,1,2
set -euo pipefail
shards=${1:?usage: scripts/slurm/submit.sh SHARDS [table options...]}
shift
mkdir -p runs/slurm
array=$(sbatch --parsable --array=0-$((shards - 1)) --export=ALL,SHARDS="${shards}" \
  scripts/slurm/table.sbatch "$@")
merge=$(sbatch --parsable --dependency=afterok:"${array%%;*}" scripts/slurm/table-merge.sbatch "$@")
echo "table shards: job ${array} (${shards} tasks); merge: job ${merge} after them"
