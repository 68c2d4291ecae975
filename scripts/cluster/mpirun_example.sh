#!/usr/bin/env bash
# lsf under mpirun (README, "Clusters"): a dataset rendered by N ranks, then trained
# data-parallel on N ranks. Every node must see DATA and RUN at the same path (shared storage).
#
#   HOSTS=node1:1,node2:1,node3:1,node4:1 DATA=/shared/lsf/full RUN=/shared/lsf/run \
#     bash scripts/cluster/mpirun_example.sh
#
# One rank per node here, each with all of its node's cores (--bind-to none; lsf's --threads 0
# then takes them all). Several ranks per node share its cores (lsf divides them). Under Slurm,
# `srun --mpi=pmix lsf ...` launches the same ranks without mpirun. The commands are tested on
# one machine by scripts/test_mpi.sh (mpirun -np 2); this multi-node form is not.
set -euo pipefail
: "${HOSTS:?set HOSTS, e.g. node1:1,node2:1 (host:slots)}"
: "${DATA:?set DATA to the dataset folder on shared storage}"
: "${RUN:?set RUN to the run folder on shared storage}"
LSF=${LSF:-lsf}
N=${N:-$(($(tr ',' '\n' <<<"$HOSTS" | wc -l)))}
MPIRUN=(mpirun -np "$N" --host "$HOSTS" --map-by node --bind-to none)

# Rank K renders shard K of N; rank 0 writes the manifest once all have finished. A rank that
# fails leaves the others' images and records: re-run the same command (each shard skips what
# it has), or that shard alone with `lsf datagen dataset ... --shard K/N` and `lsf datagen merge`.
[ -f "$DATA/manifest.json" ] || "${MPIRUN[@]}" "$LSF" datagen dataset --preset full --out "$DATA"

# Each rank shades batch_parts / N parts of every step's batch; gradients are gathered and added
# in a fixed order, so the weights equal a 1-process run's with the same batch_parts. Rank 0
# writes the checkpoints: after a failure (a node lost: mpirun ends the whole job), resume from
# the last one, on any rank count that divides batch_parts.
if [ -f "$RUN/checkpoint.bin" ]; then
  "${MPIRUN[@]}" "$LSF" train --data "$DATA" --out "$RUN" --resume
else
  "${MPIRUN[@]}" "$LSF" train --data "$DATA" --out "$RUN" ${CONFIG:+--config "$CONFIG"}
fi
"$LSF" export --run "$RUN" --out "$RUN/model.lsfw"
