#!/usr/bin/env python3
"""Writes `scenes/cornell.gltf` (+ `cornell.bin`): the Cornell box of `scenes/cornell.toml` as
glTF 2.0, from the same world-space OBJ meshes in `scenes/assets/cornell/`.

- Lambertian walls: metallic 0, `KHR_materials_specular` with specularFactor 0 (no specular
  lobe), baseColorFactor = the TOML albedos, one-sided (`doubleSided: false`).
- The light: white base, emissiveFactor = the TOML emission divided by its largest component,
  times `KHR_materials_emissive_strength` = that component, one-sided.
- The camera: a node at (0, 0, 3.9) looking down -z, yfov 39.3077 degrees, aspect ratio 1.

Usage: python3 scripts/gen_cornell_gltf.py [--check]   (--check: exit 1 if the committed
files differ from what this writes). Standard library only; the output is deterministic.
"""
import json
import math
import os
import struct
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ASSETS = os.path.join(ROOT, "scenes", "assets", "cornell")
WHITE = [0.885809, 0.698859, 0.666422]
RED = [0.570068, 0.0430135, 0.0443706]
GREEN = [0.105421, 0.37798, 0.076425]
EMISSION = [18.387, 13.9873, 6.75357]
SHAPES = [
    ("light", "light"),
    ("floor", "white"),
    ("ceiling", "white"),
    ("back", "white"),
    ("green-wall", "green"),
    ("red-wall", "red"),
    ("small-box", "white"),
    ("large-box", "white"),
]


def read_obj(path):
    verts, tris = [], []
    for line in open(path):
        f = line.split()
        if not f or f[0].startswith("#"):
            continue
        if f[0] == "v":
            verts.append([float(x) for x in f[1:4]])
        elif f[0] == "f":
            idx = [int(x.split("/")[0]) - 1 for x in f[1:]]
            for k in range(1, len(idx) - 1):
                tris.append([idx[0], idx[k], idx[k + 1]])
    return verts, tris


def build():
    blob = bytearray()
    views, accessors, meshes, nodes = [], [], [], []
    materials = []
    mat_index = {}

    def lambert(name, colour):
        mat_index[name] = len(materials)
        materials.append({
            "name": name,
            "pbrMetallicRoughness": {"baseColorFactor": colour + [1.0], "metallicFactor": 0.0,
                                     "roughnessFactor": 1.0},
            "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}},
        })

    lambert("white", WHITE)
    lambert("red", RED)
    lambert("green", GREEN)
    peak = max(EMISSION)
    mat_index["light"] = len(materials)
    materials.append({
        "name": "light",
        "pbrMetallicRoughness": {"baseColorFactor": WHITE + [1.0], "metallicFactor": 0.0,
                                 "roughnessFactor": 1.0},
        "emissiveFactor": [e / peak for e in EMISSION],
        "extensions": {"KHR_materials_specular": {"specularFactor": 0.0},
                       "KHR_materials_emissive_strength": {"emissiveStrength": peak}},
    })
    for name, mat in SHAPES:
        verts, tris = read_obj(os.path.join(ASSETS, name + ".obj"))
        start = len(blob)
        for v in verts:
            blob += struct.pack("<3f", *v)
        views.append({"buffer": 0, "byteOffset": start, "byteLength": len(blob) - start})
        lo = [min(v[k] for v in verts) for k in range(3)]
        hi = [max(v[k] for v in verts) for k in range(3)]
        # min/max as the float32 values stored.
        f32 = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(verts),
                          "type": "VEC3", "min": [f32(x) for x in lo], "max": [f32(x) for x in hi]})
        pos = len(accessors) - 1
        start = len(blob)
        for t in tris:
            blob += struct.pack("<3I", *t)
        views.append({"buffer": 0, "byteOffset": start, "byteLength": len(blob) - start})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5125,
                          "count": 3 * len(tris), "type": "SCALAR"})
        meshes.append({"name": name, "primitives": [
            {"attributes": {"POSITION": pos}, "indices": len(accessors) - 1,
             "material": mat_index[mat]}]})
        nodes.append({"name": name, "mesh": len(meshes) - 1})
    nodes.append({"name": "camera", "camera": 0, "translation": [0.0, 0.0, 3.9]})
    doc = {
        "asset": {"version": "2.0", "generator": "distray scripts/gen_cornell_gltf.py"},
        "extensionsUsed": ["KHR_materials_specular", "KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"name": "cornell", "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "cameras": [{"type": "perspective", "perspective": {
            "yfov": math.radians(39.3077), "aspectRatio": 1.0, "znear": 0.01}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"uri": "cornell.bin", "byteLength": len(blob)}],
    }
    return json.dumps(doc, indent=1) + "\n", bytes(blob)


def main():
    text, blob = build()
    out = os.path.join(ROOT, "scenes")
    if "--check" in sys.argv:
        same = (open(os.path.join(out, "cornell.gltf")).read() == text
                and open(os.path.join(out, "cornell.bin"), "rb").read() == blob)
        print("scenes/cornell.gltf and cornell.bin", "match" if same else "DIFFER")
        sys.exit(0 if same else 1)
    open(os.path.join(out, "cornell.gltf"), "w").write(text)
    open(os.path.join(out, "cornell.bin"), "wb").write(blob)
    print("wrote scenes/cornell.gltf and scenes/cornell.bin")


if __name__ == "__main__":
    main()
