#!/bin/bash
# One shard of `cargo xtask collect` per array task, written beside DATA as
# <DATA without .safetensors>.shard-<i>-of-<SHARDS>.safetensors. Submit with
# scripts/slurm/submit-collect.sh: every task gets the same collect options.
#SBATCH --job-name=subdiff-collect
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=06:00:00
#SBATCH --output=runs/slurm/collect-%A_%a.out
set -euo pipefail
: "${SHARDS:?set SHARDS to the size of the array}"
: "${DATA:?set DATA to the path of the merged dataset}"
: "${SLURM_ARRAY_TASK_ID:?run as an array job (sbatch --array=0-<SHARDS-1>)}"
cd "${SLURM_SUBMIT_DIR}"
cargo xtask collect --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" \
  --threads "${SLURM_CPUS_PER_TASK}" \
  --out "${DATA%.safetensors}.shard-${SLURM_ARRAY_TASK_ID}-of-${SHARDS}.safetensors" "$@"
