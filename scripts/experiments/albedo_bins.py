#!/usr/bin/python3
"""Error against the albedo map (bench/RESULTS.md, "The effective albedo": the diagnosis).

  albedo_bins.py PRED_DIR REF_DIR DATA

For every PRED_DIR/<image>.exr with a reference REF_DIR/<image>.exr (<image> a dataset image id,
<asset>_<hdri>_<view>), takes the interior pixels of the view's mask (DATA/gbuffer/<asset>_<view>.exr)
and bins them by that pixel's albedo (the G-buffer's albedo AOV) per channel, in steps of 0.05.
Prints each asset's mean albedo over those pixels, then, per channel and asset,
sum(prediction) / sum(reference) in linear light for each bin with more than 30 pixels: 1
everywhere means the shading follows the albedo as the path tracer does. PRED from `lsf render --model M --scene DATA/scenes/<image>.json --out PRED_DIR/<image>.exr`.
Needs python3-numpy and python3-openimageio (run it with /usr/bin/python3).
"""
import glob
import os
import sys

import numpy as np
from exr import load



if len(sys.argv) != 4:
    sys.exit(__doc__)
pred_dir, ref_dir, data = sys.argv[1:]
bins = {}  # (asset, channel, bin) -> [sum pred, sum ref, pixels]
means = {}  # asset -> [albedo sum, pixels]
for path in sorted(glob.glob(f"{pred_dir}/*.exr")):
    image = os.path.basename(path)[:-4]
    ref_path = f"{ref_dir}/{image}.exr"
    if not os.path.exists(ref_path):
        continue
    asset, view = image.split("_")[0], image.split("_")[-1]
    pred, _ = load(path)
    ref, _ = load(ref_path)
    gbuf, names = load(f"{data}/gbuffer/{asset}_{view}.exr")
    mask = gbuf[..., names.index("mask.Y")] > 0.5
    interior = mask.copy()
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        interior &= np.roll(np.roll(mask, dy, 0), dx, 1)
    albedo = gbuf[..., [names.index("albedo." + c) for c in "RGB"]][interior]
    acc = means.setdefault(asset, [np.zeros(3), 0])
    acc[0] += albedo.sum(0)
    acc[1] += len(albedo)
    p, r = pred[..., :3][interior], ref[..., :3][interior]
    for c in range(3):
        b = np.floor(albedo[:, c] / 0.05).astype(int)
        for k in np.unique(b):
            sel = b == k
            acc = bins.setdefault((asset, c, k), [0.0, 0.0, 0])
            acc[0] += p[sel, c].sum()
            acc[1] += r[sel, c].sum()
            acc[2] += int(sel.sum())
for asset, (total, n) in sorted(means.items()):
    print("%s mean albedo (R, G, B): %s" % (asset, ", ".join("%.2f" % x for x in total / n)))
for c in range(3):
    print("channel", "RGB"[c])
    for asset in sorted({a for a, _, _ in bins}):
        cells = [(k, v) for (a, ch, k), v in sorted(bins.items()) if a == asset and ch == c]
        print("  " + asset + " " + " ".join(
            "%.2f:%.3f(%d)" % (k * 0.05, v[0] / v[1], v[2]) for k, v in cells if v[2] > 30 and v[1] > 0))
