#!/usr/bin/env bash
# The main job on the built-in defaults, the whole pipeline:
#   1. installs dependencies and builds lsf (Release),
#   2. generates the demo dataset (procedural heads and HDRIs, path-traced; skipped when
#      $OUT/demo already holds a complete one),
#   3. trains the neural shader on it ($STEPS steps; resumes an interrupted run),
#   4. exports the weights file and describes it,
#   5. evaluates it with the runtime on the held-out HDRIs, views and asset (eval.json),
#   6. renders every held-out-HDRI image with the runtime (renders/*.exr + .png) and writes a
#      contact sheet, prediction | reference | error (contact_sheet.png),
#   7. renders an asset no dataset holds (a dark-skinned head of an unused seed, under an
#      interior HDRI at night or day) with the built-in general model (no --model) at 256^2,
#      beside the path tracer at 256 spp, and compares them (unseen/).
# Everything goes under out/ (override with OUT=...). About 7 minutes on 2 cores once lsf is
# built (measured 2026-12-18; README.md has the figures).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out}
JOBS=${JOBS:-$(nproc)}
STEPS=${STEPS:-1000}

bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$JOBS" --target lsf
LSF=build/cli/lsf
mkdir -p "$OUT"
DATA="$OUT/demo"
RUN="$OUT/run"

if [ ! -f "$DATA/manifest.json" ]; then
  $LSF datagen dataset --preset demo --out "$DATA" --overwrite
fi
$LSF info "$DATA"

if [ -f "$RUN/checkpoint.bin" ]; then
  $LSF train --data "$DATA" --out "$RUN" --steps "$STEPS" --resume
else
  $LSF train --data "$DATA" --out "$RUN" --steps "$STEPS"
fi
$LSF export --run "$RUN" --out "$OUT/model.lsfw"
$LSF info "$OUT/model.lsfw"

$LSF eval --model "$OUT/model.lsfw" --data "$DATA" --split test --json > "$OUT/eval.json"

mkdir -p "$OUT/renders"
for scene in "$DATA"/scenes/*.json; do
  name=$(basename "$scene" .json)
  # Held-out HDRIs only: the images whose manifest split is test_hdri.
  if grep -q "\"path\": \"beauty/$name.exr\"" "$DATA/manifest.json" &&
     python3 - "$DATA/manifest.json" "$name" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
sys.exit(0 if any(i["path"] == "beauty/%s.exr" % sys.argv[2] and i["split"] == "test_hdri"
                  for i in m["images"]) else 1)
PY
  then
    $LSF -q render --model "$OUT/model.lsfw" --scene "$scene" --out "$OUT/renders/$name.exr"
    $LSF -q render --model "$OUT/model.lsfw" --scene "$scene" --out "$OUT/renders/$name.png"
  fi
done
$LSF contact-sheet --data "$DATA" --renders "$OUT/renders" --split test_hdri \
  --out "$OUT/contact_sheet.png"
echo "main: dataset $DATA, run $RUN, model $OUT/model.lsfw, eval $OUT/eval.json,"
echo "      renders in $OUT/renders/, contact sheet $OUT/contact_sheet.png"

# 7. The built-in general model (models/general.lsfw) on an asset it never saw.
UNSEEN="$OUT/unseen"
mkdir -p "$UNSEEN"
$LSF -q datagen asset --seed 9001 --monk 8 --texture-size 512 --out "$UNSEEN/head.glb"
$LSF -q datagen hdri --kind interior --seed 9002 --width 1024 --out "$UNSEEN/interior.exr"
cat > "$UNSEEN/scene.json" <<'JSON'
{
  "asset": "head.glb",
  "hdri": {"path": "interior.exr", "rotation_deg": 40},
  "camera": {"position": [0.33, 0.06, 0.52], "look_at": [0.0, 0.01, 0.0], "up": [0, 1, 0],
             "fov_y_deg": 30, "width": 256, "height": 256}
}
JSON
$LSF -q render --scene "$UNSEEN/scene.json" --out "$UNSEEN/general.exr"
$LSF -q render --scene "$UNSEEN/scene.json" --out "$UNSEEN/general.png"
$LSF -q render-reference --scene "$UNSEEN/scene.json" --spp 256 --aov --out "$UNSEEN/reference.exr"
$LSF compare --test "$UNSEEN/general.exr" --reference "$UNSEEN/reference.exr" \
  --mask "$UNSEEN/reference.exr" --json > "$UNSEEN/compare.json"
echo "main: unseen asset with the built-in general model: $UNSEEN/general.png beside" \
  "$UNSEEN/reference.png ($(python3 -c "import json; print('%.2f dB' % json.load(open('$UNSEEN/compare.json'))['psnr'])"))"
