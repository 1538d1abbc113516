#!/usr/bin/env python3
"""The fixed-UV scenes of the accuracy comparison with Blender Cycles, as
glTF binaries with their own UVs (TEXCOORD_0, each mesh's quads laid out
apart in [0,1]²), so both bakers read the same texels (`--texcoord 0`).

    scripts/fixed_scenes.py OUT_DIR      # writes OUT_DIR/<scene>.glb

Scenes (metres, y up; every quad faces the open side):
  floor-wall   a 4 m × 4 m floor beside a 40 m long, 3 m high wall that it
               touches along one edge: one occluder for every floor texel,
               so no two occluders overlap as seen from the floor.
  cube-ground  a closed 1 m cube resting on a 4 m × 4 m ground plane: the
               cube's bottom face and the ground under it touch (contact
               faces, which must come out fully occluded).
  staircase    six steps (0.25 m rise, 0.4 m run, 2 m wide), treads and
               risers, open underneath.

Written by hand (no dependency): positions, flat normals, UVs, u32 indices,
one material per mesh.
"""

import json
import os
import struct
import sys


def quad_uv(cell, cols, rows, margin=0.02):
    """The UV rectangle of grid cell `cell` (row-major), inset by `margin`."""
    c, r = cell % cols, cell // cols
    w, h = 1.0 / cols, 1.0 / rows
    u0, v0 = c * w + margin, r * h + margin
    u1, v1 = (c + 1) * w - margin, (r + 1) * h - margin
    return [(u0, v1), (u1, v1), (u1, v0), (u0, v0)]


def mesh(quads, cols, rows):
    """quads: lists of 4 corners, counter-clockwise seen from the front."""
    pos, nrm, uv, idx = [], [], [], []
    for k, q in enumerate(quads):
        a, b, c = q[0], q[1], q[2]
        e1 = [b[i] - a[i] for i in range(3)]
        e2 = [c[i] - a[i] for i in range(3)]
        n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
        length = sum(x * x for x in n) ** 0.5
        n = [x / length for x in n]
        base = len(pos)
        pos += q
        nrm += [n] * 4
        uv += quad_uv(k, cols, rows)
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return pos, nrm, uv, idx


def floor(x0, x1, z0, z1, y=0.0):
    return [(x0, y, z1), (x1, y, z1), (x1, y, z0), (x0, y, z0)]


def box(x0, x1, y0, y1, z0, z1):
    """The six outward faces of an axis-aligned box."""
    return [
        [(x0, y1, z1), (x1, y1, z1), (x1, y1, z0), (x0, y1, z0)],  # +y
        [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],  # -y
        [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],  # +z
        [(x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0)],  # -z
        [(x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1)],  # +x
        [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)],  # -x
    ]


def scenes():
    wall = [[(0.0, 0.0, -20.0), (0.0, 0.0, 20.0), (0.0, 3.0, 20.0), (0.0, 3.0, -20.0)]]
    steps, rise, run, width = 6, 0.25, 0.4, 2.0
    stairs = []
    for s in range(steps):
        y0, y1, z = s * rise, (s + 1) * rise, -s * run
        # riser facing +z, then the tread above it facing +y
        stairs.append([(0.0, y0, z), (width, y0, z), (width, y1, z), (0.0, y1, z)])
        stairs.append([(0.0, y1, z), (width, y1, z), (width, y1, z - run), (0.0, y1, z - run)])
    ground = floor(0.0, 4.0, -2.0, 2.0)
    return {
        "floor-wall": [("floor", mesh([ground], 1, 1)), ("wall", mesh(wall, 1, 1))],
        "cube-ground": [
            ("ground", mesh([floor(-2.0, 2.0, -2.0, 2.0)], 1, 1)),
            ("cube", mesh(box(-0.5, 0.5, 0.0, 1.0, -0.5, 0.5), 3, 2)),
        ],
        "staircase": [("stairs", mesh(stairs, 4, 3))],
    }


def write_glb(path, meshes):
    blob = bytearray()
    views, accessors, gl_meshes, nodes, materials = [], [], [], [], []

    def add(data, fmt, count, kind, comp, target, minmax=None):
        while len(blob) % 4:
            blob.append(0)
        offset = len(blob)
        blob.extend(struct.pack("<" + fmt * count, *data))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(blob) - offset, "target": target})
        per = {"VEC3": 3, "VEC2": 2, "SCALAR": 1}[kind]
        acc = {"bufferView": len(views) - 1, "componentType": comp, "count": count // per, "type": kind}
        if minmax:
            acc["min"], acc["max"] = minmax
        accessors.append(acc)
        return len(accessors) - 1

    for name, (pos, nrm, uv, idx) in meshes:
        flat = [x for p in pos for x in p]
        lo = [min(p[i] for p in pos) for i in range(3)]
        hi = [max(p[i] for p in pos) for i in range(3)]
        a_pos = add(flat, "f", len(flat), "VEC3", 5126, 34962, (lo, hi))
        a_nrm = add([x for n in nrm for x in n], "f", len(flat), "VEC3", 5126, 34962)
        a_uv = add([x for t in uv for x in t], "f", 2 * len(uv), "VEC2", 5126, 34962)
        a_idx = add(idx, "I", len(idx), "SCALAR", 5125, 34963)
        materials.append({"name": name, "pbrMetallicRoughness": {"metallicFactor": 0.0}})
        gl_meshes.append({"name": name, "primitives": [{
            "attributes": {"POSITION": a_pos, "NORMAL": a_nrm, "TEXCOORD_0": a_uv},
            "indices": a_idx, "material": len(materials) - 1}]})
        nodes.append({"name": name, "mesh": len(gl_meshes) - 1})
    while len(blob) % 4:
        blob.append(0)
    doc = {
        "asset": {"version": "2.0", "generator": "aobake scripts/fixed_scenes.py"},
        "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes, "meshes": gl_meshes, "materials": materials,
        "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
    }
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(blob)
    with open(path, "wb") as f:
        f.write(struct.pack("<III", 0x46546C67, 2, total))
        f.write(struct.pack("<II", len(text), 0x4E4F534A) + text)
        f.write(struct.pack("<II", len(blob), 0x004E4942) + bytes(blob))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    for name, meshes in scenes().items():
        path = os.path.join(out, name + ".glb")
        write_glb(path, meshes)
        print(path)


if __name__ == "__main__":
    main()
