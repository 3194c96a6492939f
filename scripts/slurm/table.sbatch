#!/bin/bash
# One shard of `cargo xtask table` per array task. Submit with scripts/slurm/submit.sh (or
# see docs/cluster.md): SHARDS must equal the array's size, and every task gets the same
# table options (the arguments after the script's name).
#SBATCH --job-name=subdiff-table
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=06:00:00
#SBATCH --output=runs/slurm/table-%A_%a.out
set -euo pipefail
: "${SHARDS:?set SHARDS to the size of the array}"
: "${SLURM_ARRAY_TASK_ID:?run as an array job (sbatch --array=0-<SHARDS-1>)}"
cd "${SLURM_SUBMIT_DIR}"
# Each task's kept episodes stay on its own node's scratch when there is one; the rows go to
# the shared results/table/.
export SUBDIFF_RUNS="${TMPDIR:-runs}/subdiff-table-${SLURM_ARRAY_TASK_ID}"
cargo xtask table --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" \
  --threads "${SLURM_CPUS_PER_TASK}" "$@"
