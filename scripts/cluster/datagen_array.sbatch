#!/usr/bin/env bash
# One shard of an lsf dataset per Slurm array task (README, "Clusters"). The array's task ids
# are the shard indices 0 .. SHARDS-1; every task writes into the same folder on shared storage.
#
#   OUT=/shared/lsf/full PRESET=full SHARDS=64 \
#     sbatch --array=0-63 --export=ALL scripts/cluster/datagen_array.sbatch
#   sbatch --dependency=afterok:<array job id> --export=ALL \
#     --wrap "lsf datagen merge /shared/lsf/full"
# (scripts/cluster/submit_datagen.sh does both). A failed task is re-run alone with the same
# SHARDS, e.g. `sbatch --array=17 ...`: it skips the images its shard record already holds.
# Untested here (no Slurm on the development machine); the lsf commands it runs are tested by
# scripts/test_mpi.sh.
#SBATCH --job-name=lsf-datagen
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=16
#SBATCH --time=02:00:00
#SBATCH --output=lsf-datagen-%A_%a.out
set -euo pipefail
: "${OUT:?set OUT to the dataset folder on shared storage}"
PRESET=${PRESET:-full}
LSF=${LSF:-lsf}
# The shard count must not come from the array's size: a re-run of one task is an array of 1.
SHARDS=${SHARDS:-$((SLURM_ARRAY_TASK_MAX + 1))}
K=${SLURM_ARRAY_TASK_ID:?submit with sbatch --array}
# --overwrite would discard the other tasks' shard records; EXTRA_ARGS takes the preset
# overrides (--seed, --size, --train-spp, ...), the same for every task.
# shellcheck disable=SC2086
exec "$LSF" --threads "${SLURM_CPUS_PER_TASK:-0}" datagen dataset --preset "$PRESET" \
  --out "$OUT" --shard "$K/$SHARDS" ${EXTRA_ARGS:-}
