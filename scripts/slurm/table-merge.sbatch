#!/bin/bash
# After every shard: rebuild results/table/table.md and its charts from all the rows. Give it
# the same table options as the shards.
#SBATCH --job-name=subdiff-table-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=00:20:00
#SBATCH --output=runs/slurm/table-merge-%j.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR}"
cargo xtask table --report-only "$@"
