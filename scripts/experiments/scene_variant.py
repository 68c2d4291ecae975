#!/usr/bin/env python3
"""Writes a variant of a scene file: its asset and HDRI paths made absolute (so the variant may
live in another folder), then the top-level fields of a JSON object set over it.
    usage: scene_variant.py SCENE.json OUT.json '{"material": {"albedo": [0, 0, 0]}}'"""
import json
import os
import sys

scene_path, out_path, fields = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
scene = json.load(open(scene_path))
base = os.path.dirname(os.path.abspath(scene_path))
if isinstance(scene.get("asset"), str):
    scene["asset"] = os.path.join(base, scene["asset"])
if isinstance(scene.get("hdri"), dict) and "path" in scene["hdri"]:
    scene["hdri"]["path"] = os.path.join(base, scene["hdri"]["path"])
scene.update(fields)
json.dump(scene, open(out_path, "w"), indent=2)
