#!/usr/bin/env bash
# Light that crosses thin parts unscattered (bench/RESULTS.md, "Each image taken apart"): a
# case of an `lsf bench generalization --out OUT` run with albedo 0, lit by a white upper
# hemisphere (black below), path-traced with the skin's mean free paths and with them cut to
# 0.01 mm (where nothing crosses), and the runtime's image. Prints the masked per-channel mean
# ratio of the skin's image and of the runtime's to the short-path one: a grey light gives a
# grey ratio unless light crosses the medium.
#   usage: scripts/experiments/thin_light.sh OUT [IMAGE, default external_sky_96] [SPP, 256]
set -euo pipefail
OUT=$(realpath "$1")
N=${2:-external_sky_96}
SPP=${3:-256}
HERE=$(dirname "$(realpath "$0")")
LSF=$(realpath "$HERE/../../build/cli/lsf")
DIR="$OUT/thin_light"
mkdir -p "$DIR"
oiiotool --pattern constant:color=1,1,1 512x128 3 --pattern constant:color=0,0,0 512x128 3 \
  --mosaic 1x2 -d float -o "$DIR/upper.exr"
for v in skin short; do
  material='{"albedo": [0, 0, 0]}'
  [ "$v" = short ] && material='{"albedo": [0, 0, 0], "mfp_mm": [0.01, 0.01, 0.01]}'
  "$HERE/scene_variant.py" "$OUT/scenes/$N.json" "$DIR/${N}_$v.json" \
    "{\"hdri\": {\"path\": \"$DIR/upper.exr\", \"rotation_deg\": 0}, \"material\": $material}"
  "$LSF" -q render-reference --scene "$DIR/${N}_$v.json" --spp "$SPP" --out "$DIR/${N}_$v.pt.exr"
done
"$LSF" -q render --scene "$DIR/${N}_skin.json" --out "$DIR/${N}.rt.exr"
ratio() {
  "$LSF" -q compare --test "$1" --reference "$DIR/${N}_short.pt.exr" \
    --mask "$OUT/references/${N}_aovs.exr" --json |
    python3 -c "import json,sys; print(' / '.join('%.3f' % x for x in json.load(sys.stdin)['mean_ratio']))"
}
echo "$N, albedo 0, white upper hemisphere, against the 0.01 mm path tracer:"
echo "  path tracer, the skin's mean free paths: $(ratio "$DIR/${N}_skin.pt.exr")"
echo "  runtime:                                 $(ratio "$DIR/${N}.rt.exr")"
