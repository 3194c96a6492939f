#!/bin/bash
# After every collection shard: `cargo xtask merge` of the SHARDS shard files into DATA.
#SBATCH --job-name=subdiff-collect-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --output=runs/slurm/collect-merge-%j.out
set -euo pipefail
: "${SHARDS:?set SHARDS to the number of shards}"
: "${DATA:?set DATA to the path of the merged dataset}"
cd "${SLURM_SUBMIT_DIR}"
shards=()
for ((i = 0; i < SHARDS; i++)); do
  shards+=("${DATA%.safetensors}.shard-${i}-of-${SHARDS}.safetensors")
done
cargo xtask merge --out "${DATA}" "${shards[@]}"
