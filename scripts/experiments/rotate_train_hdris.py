#!/usr/bin/env python3
"""Copy a dataset and add training images of its training HDRIs at other rotations (the rotated-HDRI
rows of bench/RESULTS.md, "The diffusion term"). Test, val and existing images are linked, not
re-rendered, so the held-out sets stay identical.

  rotate_train_hdris.py SRC DST DEGREES [LSF]     e.g.  demo demo_rot 90,180,270 build/cli/lsf

The new images are rendered with `lsf render-reference` at the dataset's training spp.
"""
import json
import os
import subprocess
import sys

src, dst, degrees = sys.argv[1], sys.argv[2], [float(x) for x in sys.argv[3].split(",")]
lsf = sys.argv[4] if len(sys.argv) > 4 else "build/cli/lsf"
os.makedirs(f"{dst}/beauty", exist_ok=True)
os.makedirs(f"{dst}/scenes", exist_ok=True)
for d in ("assets", "hdris", "gbuffer"):
    if not os.path.exists(f"{dst}/{d}"):
        os.symlink(os.path.abspath(f"{src}/{d}"), f"{dst}/{d}")
for d in ("beauty", "scenes"):
    for f in os.listdir(f"{src}/{d}"):
        if not os.path.exists(f"{dst}/{d}/{f}"):
            os.symlink(os.path.abspath(f"{src}/{d}/{f}"), f"{dst}/{d}/{f}")
m = json.load(open(f"{src}/manifest.json"))
spp = m["renderer"]["train_spp"]
train = lambda entries: [e for e in entries if e["split"] == "train"]
seed = 1000
for h in train(m["hdris"]):
    for deg in degrees:
        hid = f"{h['id']}r{int(deg)}"
        m["hdris"].append(dict(h, id=hid, rotation_deg=deg))
        for a in train(m["assets"]):
            for v in train(m["views"]):
                name = f"{a['id']}_{hid}_{v['id']}"
                scene = {"asset": f"../{a['path']}", "camera": v["camera"],
                         "hdri": {"path": f"../{h['path']}", "rotation_deg": deg, "scale": 1.0}}
                json.dump(scene, open(f"{dst}/scenes/{name}.json", "w"))
                seed += 1
                out = f"{dst}/beauty/{name}.exr"
                if not os.path.exists(out):
                    subprocess.run([lsf, "-q", "render-reference", "--scene",
                                    f"{dst}/scenes/{name}.json", "--out", out, "--spp", str(spp),
                                    "--seed", str(seed)], check=True)
                m["images"].append({"asset": a["id"], "hdri": hid, "view": v["id"],
                                    "path": f"beauty/{name}.exr", "render_seconds": 0.0,
                                    "seed": seed, "split": "train", "spp": spp})
json.dump(m, open(f"{dst}/manifest.json", "w"), indent=1)
print(f"{dst}: {len(m['images'])} images")
