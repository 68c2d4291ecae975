#!/usr/bin/python3
"""Where an image's error lies (bench/RESULTS.md, "The diffusion term": the diagnosis).

  error_report.py PRED.exr REF.exr GBUFFER.exr

Prints the masked, tone-mapped PSNR as `lsf compare` computes it (exposure 0.18 / masked median
luminance of the reference, clamp, sRGB), per channel, and after a (2r+1)^2 box blur of the
error for r = 1, 2, 4 (pixel noise averages out, structured error stays), and the mean prediction
over the mean reference per channel in linear light (a colour cast), and the PSNR once that
cast is divided out. Needs the Debian
packages python3-numpy and python3-openimageio (run it with /usr/bin/python3).
"""
import sys

import numpy as np
from exr import load
from numpy.lib.stride_tricks import sliding_window_view



if len(sys.argv) != 4:
    sys.exit(__doc__)
pred, _ = load(sys.argv[1])
ref, _ = load(sys.argv[2])
gbuf, names = load(sys.argv[3])
if "mask.Y" not in names:
    sys.exit(f"{sys.argv[3]}: no mask.Y channel (expected a dataset G-buffer)")
mask = gbuf[..., names.index("mask.Y")] > 0.5
pred, ref = pred[..., :3], ref[..., :3]
lum = lambda x: 0.2126 * x[..., 0] + 0.7152 * x[..., 1] + 0.0722 * x[..., 2]
k = 0.18 / np.median(lum(ref)[mask])


def tonemap(x):
    c = np.clip(k * x, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


err = (tonemap(pred) - tonemap(ref)) * mask[..., None]
psnr = lambda mse: 10 * np.log10(1.0 / mse)
print("PSNR %.2f dB" % psnr((err[mask] ** 2).mean()))
print("per channel (R, G, B): " + ", ".join("%.2f" % psnr((err[mask][:, c] ** 2).mean()) for c in range(3)))
# A colour cast: the masked mean of the prediction over the reference's, linear light.
print("mean prediction / reference (R, G, B): " +
      ", ".join("%.3f" % (pred[mask][:, c].mean() / ref[mask][:, c].mean()) for c in range(3)))
# What a per-channel gain (the masked mean ratio) alone would give: a cast's share of the error.
gain = ref[mask].mean(0) / np.maximum(pred[mask].mean(0), 1e-30)
gained = (tonemap(pred * gain) - tonemap(ref)) * mask[..., None]
print("PSNR after a per-channel gain: %.2f dB" % psnr((gained[mask] ** 2).mean()))
for r in (1, 2, 4):
    pad = lambda x: np.pad(x, ((r, r), (r, r)) + ((0, 0),) * (x.ndim - 2))
    box = lambda x: sliding_window_view(pad(x), (2 * r + 1, 2 * r + 1), (0, 1)).sum((-1, -2))
    weight = np.maximum(box(mask.astype(float)), 1.0)
    blurred = box(err) / weight[..., None]
    print("error blurred %dx%d: %.2f dB" % (2 * r + 1, 2 * r + 1, psnr((blurred[mask] ** 2).mean())))
