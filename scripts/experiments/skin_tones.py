#!/usr/bin/env python3
"""Skin tones the training data never showed (bench/RESULTS.md, "The effective albedo"): dataset
scenes re-rendered with the asset's albedo map scaled by K (the scene's "material.albedo"
override multiplies the map), by the path tracer and by each weights file, scored with
`lsf compare` on the view's G-buffer mask.

  skin_tones.py DATA OUT LSF K[,K...] SCENE[,SCENE...] MODEL.lsfw [MODEL.lsfw ...]
  e.g.  skin_tones.py demo tones build/cli/lsf 0.45,0.25 \\
            head2_studio0_view0,head2_sky1_view2,head0_sky1_view5 v5.lsfw v6.lsfw

References: 1024 spp, seed 1, rendered once and reused. Prints one line per (scene, K, model).
"""
import json
import os
import subprocess
import sys

data, out, lsf = sys.argv[1], sys.argv[2], sys.argv[3]
scales = [float(k) for k in sys.argv[4].split(",")]
scenes = sys.argv[5].split(",")
models = sys.argv[6:]
if not models:
    sys.exit(__doc__)
os.makedirs(out, exist_ok=True)


def run(*args):
    return subprocess.run([lsf, "--quiet", *args], check=True, capture_output=True, text=True).stdout


for name in scenes:
    scene = json.load(open(f"{data}/scenes/{name}.json"))
    scene["asset"] = os.path.abspath(f"{data}/scenes/{scene['asset']}")
    scene["hdri"]["path"] = os.path.abspath(f"{data}/scenes/{scene['hdri']['path']}")
    asset, view = name.split("_")[0], name.split("_")[-1]
    mask = f"{data}/gbuffer/{asset}_{view}.exr"
    for k in scales:
        tag = f"{name}_x{k:g}"
        scene["material"] = {"albedo": [k, k, k]}
        path = f"{out}/{tag}.json"
        json.dump(scene, open(path, "w"), indent=1)
        ref = f"{out}/{tag}_reference.exr"
        if not os.path.exists(ref):
            run("render-reference", "--scene", path, "--out", ref, "--spp", "1024", "--seed", "1")
        for model in models:
            img = f"{out}/{tag}_{os.path.basename(model)[:-5]}.exr"
            run("render", "--model", model, "--scene", path, "--out", img)
            m = json.loads(run("compare", "--test", img, "--reference", ref, "--mask", mask,
                               "--json"))
            print(f"{tag} {model}: {m['psnr']:.2f} dB, SSIM {m['ssim']:.4f}", flush=True)
