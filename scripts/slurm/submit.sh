#!/bin/bash
# Submits the table as SHARDS array tasks, then the merge once all of them have succeeded.
# Usage: scripts/slurm/submit.sh SHARDS [table options...]
# e.g.   scripts/slurm/submit.sh 16 --sets authored --seeds 0,1,2
# Environment (optional): TASK_CPUS and TASK_MEM, what each array task asks for (default: the
# #SBATCH lines of table.sbatch; its table runs on TASK_CPUS threads); SLURM_OUT, the folder
# of the jobs' logs (default: runs/slurm).
set -euo pipefail
shards=${1:?usage: scripts/slurm/submit.sh SHARDS [table options...]}
shift
out=${SLURM_OUT:-runs/slurm}
mkdir -p "${out}"
resources=()
[[ -n "${TASK_CPUS:-}" ]] && resources+=(--cpus-per-task="${TASK_CPUS}")
[[ -n "${TASK_MEM:-}" ]] && resources+=(--mem="${TASK_MEM}")
array=$(sbatch --parsable --array=0-$((shards - 1)) --export=ALL,SHARDS="${shards}" \
  "${resources[@]}" --output="${out}/table-%A_%a.out" scripts/slurm/table.sbatch "$@")
# A shard that fails or is cancelled cancels the merge too (it would wait forever).
merge=$(sbatch --parsable --dependency=afterok:"${array%%;*}" --kill-on-invalid-dep=yes \
  --output="${out}/table-merge-%j.out" scripts/slurm/table-merge.sbatch "$@")
echo "table shards: job ${array} (${shards} tasks); merge: job ${merge} after them"
echo "if a shard fails or is cancelled, its merge is cancelled too: run this same command again;"
echo "the rows already written are current and skipped, so only the missing work runs"
