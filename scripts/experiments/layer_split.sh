#!/usr/bin/env bash
# Takes every 96^2 image of an `lsf bench generalization --out OUT` run apart into its specular
# and diffuse layers (bench/RESULTS.md, "Generalization", "Each image taken apart"):
#   - the runtime's layers: `lsf render --scene OUT/scenes/<image>.json --layer specular|diffuse`;
#   - the path tracer's: the scene with albedo 0 (its specular, plus the light that crosses thin
#     parts unscattered) and the cached full reference minus it (its diffuse).
# Prints per image the path tracer's specular share and the two layers' mean ratios (runtime /
# path tracer, R G B, masked). The albedo-0 references are cached in OUT/layers.
#   usage: scripts/experiments/layer_split.sh OUT [MODEL.lsfw] [SPP]
set -euo pipefail
OUT=$(realpath "$1")
MODEL=${2:-}
SPP=${3:-512}
HERE=$(dirname "$(realpath "$0")")
LSF=$(realpath "$HERE/../../build/cli/lsf")
TAG=$(basename "${MODEL:-general}" .lsfw)
mkdir -p "$OUT/layers"
ratio() {  # test reference mask -> "R G B" mean ratio
  "$LSF" -q compare --test "$1" --reference "$2" --mask "$3" --json |
    python3 -c "import json,sys; print(' '.join('%.3f' % x for x in json.load(sys.stdin)['mean_ratio']))"
}
for scene in "$OUT"/scenes/*_96.json; do
  n=$(basename "$scene" .json)
  a0="$OUT/layers/${n}_albedo0"
  "$HERE/scene_variant.py" "$scene" "$a0.json" '{"material": {"albedo": [0, 0, 0]}}'
  [ -f "$a0.exr" ] || "$LSF" -q render-reference --scene "$a0.json" --spp "$SPP" --out "$a0.exr"
  [ -f "$a0.diffuse.exr" ] || oiiotool "$OUT/references/$n.exr" "$a0.exr" --sub -o "$a0.diffuse.exr"
  for layer in specular diffuse; do
    "$LSF" -q render ${MODEL:+--model "$MODEL"} --scene "$scene" --layer "$layer" \
      --out "$OUT/layers/${n}_${TAG}_$layer.exr"
  done
  mask="$OUT/references/${n}_aovs.exr"
  echo "$n | spec share $(ratio "$a0.exr" "$OUT/references/$n.exr" "$mask")" \
    "| spec ratio $(ratio "$OUT/layers/${n}_${TAG}_specular.exr" "$a0.exr" "$mask")" \
    "| diffuse ratio $(ratio "$OUT/layers/${n}_${TAG}_diffuse.exr" "$a0.diffuse.exr" "$mask")"
done
