#!/usr/bin/env bash
# Trains the built-in general model, models/general.lsfw (README "The general model"), from
# nothing: the `general` dataset preset at the committed seed (models/README.md), the committed
# training config (models/general.train.json), export over models/general.lsfw. Rebuild lsf
# afterwards to compile the new weights into the runtime. About 40 minutes on 2 cores.
# Resumes: a finished dataset is reused, an interrupted run continues from its checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/general}
SEED=18  # the general dataset's seed (also the preset's default)

bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target lsf
LSF=build/cli/lsf
mkdir -p "$OUT"
if [ ! -f "$OUT/dataset/manifest.json" ]; then
  $LSF datagen dataset --preset general --seed "$SEED" --out "$OUT/dataset" --overwrite
fi
if [ -f "$OUT/run/checkpoint.bin" ]; then
  $LSF train --data "$OUT/dataset" --out "$OUT/run" --resume
else
  $LSF train --data "$OUT/dataset" --out "$OUT/run" --config models/general.train.json
fi
$LSF export --run "$OUT/run" --out models/general.lsfw
$LSF info models/general.lsfw
cmake --build build -j"$(nproc)" --target lsf
echo "train_general: models/general.lsfw from $OUT/run (dataset $OUT/dataset)"
