#!/usr/bin/python3
"""Mean radiance per channel over the central disc of a sphere's image (bench/RESULTS.md, "The
ground truth's albedo convention"): the disc of half the sphere's image radius about the mask's
centroid, and the whole mask for comparison.

  disc_mean.py IMAGE.exr      (an `lsf render-reference --aov` EXR: beauty R, G, B and mask.Y)

Needs the Debian packages python3-numpy and python3-openimageio (run it with /usr/bin/python3).
"""
import sys

import numpy as np
from exr import load

if len(sys.argv) != 2:
    sys.exit(__doc__)
px, names = load(sys.argv[1])
if "mask.Y" not in names:
    sys.exit(f"{sys.argv[1]}: no mask.Y channel (render it with --aov)")
mask = px[..., names.index("mask.Y")] > 0.5
if not mask.any():
    sys.exit(f"{sys.argv[1]}: the mask is empty")
ys, xs = np.nonzero(mask)
radius = np.sqrt(mask.sum() / np.pi)
yy, xx = np.mgrid[0:mask.shape[0], 0:mask.shape[1]]
disc = np.hypot(yy - ys.mean(), xx - xs.mean()) < 0.5 * radius
for name, region in (("central disc", disc & mask), ("whole mask", mask)):
    means = [float(px[..., c][region].mean()) for c in range(3)]
    print(f"{name}: {int(region.sum())} pixels, mean R G B = " + " ".join(f"{m:.4f}" for m in means))
