#!/usr/bin/env bash
# Traces the outlier pixels of one image of an `lsf bench generalization --out OUT` run to the
# runtime's layers (bench/RESULTS.md, "Generalization", the outliers at 512^2): renders the
# image's scene whole and as its specular and diffuse layers (`lsf render --layer`; extra
# arguments go to every render, e.g. --exact-visibility), finds the outliers as the bench does
# (luminance below 0.35x or above 3x the reference blurred over the mask, sigma 1.5 px, the 5 x 5
# neighbourhood all surface), and prints how many are dark and bright, each layer's share of the
# blurred reference there, and where they cluster (24-pixel cells).
#   usage: scripts/experiments/outlier_layers.sh OUT [IMAGE, default head_mst8.5_interior_512] [RENDER ARGS...]
set -euo pipefail
OUT=$(realpath "$1")
N=${2:-head_mst8.5_interior_512}
shift $(($# >= 2 ? 2 : $#))
LSF=$(realpath "$(dirname "$0")/../../build/cli/lsf")
DIR="$OUT/outliers"
mkdir -p "$DIR"
dump() {  # exr channels txt
  oiiotool "$1" --ch "$2" -o "$DIR/tmp.exr" && oiiotool --dumpdata "$DIR/tmp.exr" > "$3"
}
for layer in all specular diffuse; do
  "$LSF" -q render "$@" --scene "$OUT/scenes/$N.json" --layer "$layer" --out "$DIR/${N}_$layer.exr"
  dump "$DIR/${N}_$layer.exr" R,G,B "$DIR/${N}_$layer.txt"
done
dump "$OUT/references/$N.exr" R,G,B "$DIR/${N}_reference.txt"
dump "$OUT/references/${N}_aovs.exr" mask.Y "$DIR/${N}_mask.txt"
python3 - "$DIR/$N" <<'PY'
import math, sys
from collections import Counter
def load(name):
    rows, W, H = [], 0, 0
    for line in open(f"{sys.argv[1]}_{name}.txt"):
        if line.startswith("    Pixel ("):
            xy, vals = line.split(":")
            x, y = (int(v) for v in xy[xy.index("(") + 1:xy.index(")")].split(","))
            W, H = max(W, x + 1), max(H, y + 1)
            rows.append([float(v) for v in vals.split()])
    return rows, W, H
ref, W, H = load("reference")
rt, spec, diff = load("all")[0], load("specular")[0], load("diffuse")[0]
mask = [m[0] > 0.5 for m in load("mask")[0]]
lum = lambda p: 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
R = 4
w = [math.exp(-0.5 * k * k / 2.25) for k in range(-R, R + 1)]
def blur(v, along_y):
    out = [0.0] * len(v)
    for y in range(H):
        for x in range(W):
            s = ws = 0.0
            for k in range(-R, R + 1):
                xx = x if along_y else min(max(x + k, 0), W - 1)
                yy = min(max(y + k, 0), H - 1) if along_y else y
                if mask[yy * W + xx]:
                    s += w[k + R] * v[yy * W + xx]
                    ws += w[k + R]
            out[y * W + x] = s / ws if ws > 0 else 0.0
    return out
b = blur(blur([lum(p) if mask[i] else 0.0 for i, p in enumerate(ref)], False), True)
lit = sorted(lum(ref[i]) for i in range(W * H) if mask[i])
median = lit[len(lit) // 2]
found = {"dark": [], "bright": []}
for y in range(2, H - 2):
    for x in range(2, W - 2):
        i = y * W + x
        if not all(mask[(y + dy) * W + x + dx] for dy in range(-2, 3) for dx in range(-2, 3)):
            continue
        if b[i] < 1e-3 * median:
            continue
        r = lum(rt[i]) / b[i]
        if r < 0.35 or r > 3.0:
            found["dark" if r < 0.35 else "bright"].append((x, y, lum(spec[i]) / b[i], lum(diff[i]) / b[i]))
print(f"{sys.argv[1]}: {sum(len(v) for v in found.values())} outliers")
for kind, px in found.items():
    if not px:
        continue
    s = sum(p[2] for p in px) / len(px)
    d = sum(p[3] for p in px) / len(px)
    by = Counter("specular" if p[2] > p[3] else "diffuse" for p in px)
    cells = Counter((p[0] // 24 * 24, p[1] // 24 * 24) for p in px).most_common(6)
    print(f"  {kind} {len(px)}: specular / blurred reference {s:.2f}, diffuse {d:.2f};"
          f" larger layer {dict(by)}; cells (x, y) {cells}")
PY
