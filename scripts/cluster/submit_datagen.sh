#!/usr/bin/env bash
# Submits an lsf dataset as a Slurm array of SHARDS tasks and its merge, which runs once every
# task has succeeded (README, "Clusters"):
#
#   OUT=/shared/lsf/full PRESET=full SHARDS=64 bash scripts/cluster/submit_datagen.sh
#
# If a task fails, the merge stays pending (its dependency can never be met): re-run the task
# (`SHARDS=64 ... sbatch --array=K --export=ALL scripts/cluster/datagen_array.sbatch`), then
# `lsf datagen merge $OUT` (scancel the pending merge, or submit a new one). Untested here
# (no Slurm on the development machine).
set -euo pipefail
: "${OUT:?set OUT to the dataset folder on shared storage}"
: "${SHARDS:?set SHARDS, the number of array tasks}"
export OUT SHARDS PRESET=${PRESET:-full} LSF=${LSF:-lsf}
here="$(cd "$(dirname "$0")" && pwd)"
array=$(sbatch --parsable --array="0-$((SHARDS - 1))" --export=ALL "$here/datagen_array.sbatch")
array=${array%%;*}  # --parsable prints "jobid[;cluster]"
merge=$(sbatch --parsable --dependency="afterok:$array" --job-name=lsf-merge --ntasks=1 \
  --time=00:30:00 --output=lsf-merge-%j.out --wrap "\"$LSF\" datagen merge \"$OUT\"")
echo "array job $array ($SHARDS shards), merge job ${merge%%;*} -> $OUT"
