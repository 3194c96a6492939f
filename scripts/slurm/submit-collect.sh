#!/bin/bash
# Submits a collection as SHARDS array tasks, then the merge of their shards into OUT once all
# of them have succeeded.
# Usage: scripts/slurm/submit-collect.sh SHARDS OUT [collect options...]
# e.g.   scripts/slurm/submit-collect.sh 8 runs/data/notebook.safetensors --task notebook
# Environment (optional): TASK_CPUS, TASK_MEM and SLURM_OUT as for submit.sh.
set -euo pipefail
shards=${1:?usage: scripts/slurm/submit-collect.sh SHARDS OUT [collect options...]}
data=${2:?usage: scripts/slurm/submit-collect.sh SHARDS OUT [collect options...]}
shift 2
out=${SLURM_OUT:-runs/slurm}
mkdir -p "${out}"
resources=()
[[ -n "${TASK_CPUS:-}" ]] && resources+=(--cpus-per-task="${TASK_CPUS}")
[[ -n "${TASK_MEM:-}" ]] && resources+=(--mem="${TASK_MEM}")
array=$(sbatch --parsable --array=0-$((shards - 1)) --export=ALL,SHARDS="${shards}",DATA="${data}" \
  "${resources[@]}" --output="${out}/collect-%A_%a.out" scripts/slurm/collect.sbatch "$@")
merge=$(sbatch --parsable --dependency=afterok:"${array%%;*}" --kill-on-invalid-dep=yes \
  --export=ALL,SHARDS="${shards}",DATA="${data}" --output="${out}/collect-merge-%j.out" \
  scripts/slurm/collect-merge.sbatch)
echo "collection shards: job ${array} (${shards} tasks); merge: job ${merge} after them"
echo "if a shard fails or is cancelled, its merge is cancelled too: run this same command again;"
echo "each shard resumes from its chunks already written"
