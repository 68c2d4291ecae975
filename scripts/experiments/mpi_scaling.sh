#!/usr/bin/env bash
# 1 rank against 2 ranks, one thread each (bench/RESULTS.md, "Clusters"): the tiny dataset
# rendered, and 30 training steps of the default model (8192 rows) on it, REPS times each,
# interleaved so that a change in the machine's load hits all three alike.
#
#   bash scripts/experiments/mpi_scaling.sh [OUT]   # OUT defaults to /tmp/lsf-mpi-scaling
#
# Prints one line per run: its load average, wall / user / sys seconds (/usr/bin/time) and the
# lines lsf logs: the dataset's images and seconds, the trainer's ms per step, gradient exchange
# and wait for the slowest rank.
set -u
cd "$(dirname "$0")/../.."
LSF=${LSF:-$PWD/build/cli/lsf}
T=${1:-/tmp/lsf-mpi-scaling}
REPS=${REPS:-5}
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_vader_single_copy_mechanism=none
MPIRUN=(mpirun -np 2 --bind-to core)
mkdir -p "$T"
[ -f "$T/data/manifest.json" ] || "$LSF" -q datagen dataset --preset tiny --out "$T/data"
echo '{"steps": 30, "val_interval": 0, "checkpoint_interval": 0, "val_images": 1}' >"$T/parts1.json"
echo '{"steps": 30, "val_interval": 0, "checkpoint_interval": 0, "val_images": 1, "batch_parts": 2}' >"$T/parts2.json"
run() {
  local label=$1
  shift
  local load out
  load=$(cut -d' ' -f1 /proc/loadavg)
  out=$({ /usr/bin/time -f "TIME %e s wall, %U s user, %S s sys" "$@"; } 2>&1)
  echo "$label | load $load | $(grep '^TIME' <<<"$out" | tail -1 | cut -c6-) |" \
    "$(grep -E 'images in|merged|train: ' <<<"$out" | sed 's/^\[info\] //' | tr '\n' ' ')"
}
for _ in $(seq "$REPS"); do
  rm -rf "$T/g1" "$T/g2" "$T/r1" "$T/r2" "$T/r3"
  run "datagen tiny, 1 rank" "$LSF" --threads 1 datagen dataset --preset tiny --out "$T/g1"
  run "datagen tiny, 2 ranks" "${MPIRUN[@]}" "$LSF" --threads 1 datagen dataset --preset tiny --out "$T/g2"
  run "train, 1 rank, batch_parts 1" "$LSF" --threads 1 train --data "$T/data" --out "$T/r1" --config "$T/parts1.json"
  run "train, 1 rank, batch_parts 2" "$LSF" --threads 1 train --data "$T/data" --out "$T/r2" --config "$T/parts2.json"
  run "train, 2 ranks (batch_parts 2)" "${MPIRUN[@]}" "$LSF" --threads 1 train --data "$T/data" --out "$T/r3" --config "$T/parts1.json"
done
