#!/usr/bin/env bash
# The runtime on opaque materials against the path tracer (bench/RESULTS.md, "Opaque
# materials"): the MST 5 held-out head of an `lsf bench generalization --out OUT` run as
# `lambert` and `ggx` under its overcast and sky HDRIs, and the MST 2 head as `lambert` under
# the interior, 96^2, 512 spp; the runtime with the physical opaque shading (default) and with
# `--learned-opaque`. Prints masked PSNR and the per-channel mean ratio of each.
#   usage: scripts/experiments/opaque_materials.sh OUT [MODEL.lsfw]
set -euo pipefail
OUT=$(realpath "$1")
MODEL=${2:-}
HERE=$(dirname "$(realpath "$0")")
LSF=$(realpath "$HERE/../../build/cli/lsf")
DIR="$OUT/opaque"
mkdir -p "$DIR"
score() {  # test reference mask
  "$LSF" -q compare --test "$1" --reference "$2" --mask "$3" --json |
    python3 -c "import json,sys; d=json.load(sys.stdin); print('%.2f dB, %s' % (d['psnr'], ' / '.join('%.3f' % x for x in d['mean_ratio'])))"
}
for c in head_mst5_overcast:lambert head_mst5_overcast:ggx head_mst5_sky:lambert \
         head_mst5_sky:ggx head_mst2_interior:lambert; do
  n=${c%%:*}_96
  m=${c##*:}
  s="$DIR/${n}_$m.json"
  "$HERE/scene_variant.py" "$OUT/scenes/$n.json" "$s" "{\"material\": {\"type\": \"$m\"}}"
  [ -f "${s%.json}.pt.exr" ] || "$LSF" -q render-reference --scene "$s" --spp 512 --out "${s%.json}.pt.exr"
  for flag in "" --learned-opaque; do
    "$LSF" -q render ${MODEL:+--model "$MODEL"} $flag --scene "$s" --out "${s%.json}.rt.exr"
    echo "$n $m ${flag:-physical}: $(score "${s%.json}.rt.exr" "${s%.json}.pt.exr" "$OUT/references/${n}_aovs.exr")"
  done
done
