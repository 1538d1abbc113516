"""Cycles AO bake of an aobake-baked glTF into its own bake UV set.

Run by scripts/blender-compare, inside Blender:

    blender -b --factory-startup --python scripts/blender_ao_bake.py -- \
        BAKED.glb OUT_DIR SIZE SAMPLES DISTANCE

For every material whose occlusionTexture is an aobake map (image name
"<mesh>.ao"), the objects using it are baked with Cycles' AO bake (SAMPLES
samples, World light_settings.distance = DISTANCE world units, hits on both
sides of a face) into a SIZE x SIZE float image through the UV set that
occlusionTexture.texCoord names, and the result is written as
OUT_DIR/<mesh>.ao.png (16-bit grey, linear, row 0 = top, like aobake's
maps), so `aobake compare` reads it texel for texel against aobake's maps.
Prints "BAKE_SECONDS <s>" for the bake itself (import excluded).
"""

import json
import os
import struct
import sys
import time
import zlib

argv = sys.argv[sys.argv.index("--") + 1:]
glb_path, out_dir = argv[0], argv[1]
size, samples, distance = int(argv[2]), int(argv[3]), float(argv[4])

import numpy as np  # noqa: E402

# Blender 3.4's glTF importer uses np.bool, which numpy 1.24 removed.
if not hasattr(np, "bool"):
    np.bool = bool

import bpy  # noqa: E402


def gltf_json(path):
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        length = struct.unpack_from("<I", data, 12)[0]
        return json.loads(data[20:20 + length])
    return json.loads(data)


def write_png16(path, a):
    """a: H x W floats, row 0 = top; written as 16-bit greyscale PNG."""
    h, w = a.shape
    v = (np.clip(a, 0.0, 1.0) * 65535.0 + 0.5).astype(">u2")
    raw = b"".join(b"\x00" + v[r].tobytes() for r in range(h))

    def chunk(tag, body):
        return (struct.pack(">I", len(body)) + tag + body
                + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF))

    png = (b"\x89PNG\r\n\x1a\n"
           + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 6))
           + chunk(b"IEND", b""))
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(png)
    os.replace(tmp, path)


doc = gltf_json(glb_path)
# aobake map name -> texCoord of its occlusionTexture.
texcoord = {}
for m in doc.get("materials", []):
    occ = m.get("occlusionTexture")
    if occ is None:
        continue
    src = doc["textures"][occ["index"]].get("source")
    name = doc["images"][src].get("name", "") if src is not None else ""
    if name.endswith(".ao"):
        texcoord[name] = occ.get("texCoord", 0)
if not texcoord:
    sys.exit("no aobake occlusion maps in %s" % glb_path)

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb_path)
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = samples
# Debian's Blender is built without OpenImageDenoise; with denoising on
# (the default) the bake silently writes zeros. A bake is compared raw anyway.
scene.cycles.use_denoising = False
# Exactly SAMPLES samples per texel (adaptive sampling would stop early at its
# noise threshold, and the sample counts would mean nothing).
scene.cycles.use_adaptive_sampling = False
if scene.world is None:
    scene.world = bpy.data.worlds.new("World")
scene.world.light_settings.distance = distance

targets = {}
baked = []
for obj in scene.objects:
    if obj.type != "MESH":
        continue
    uses = []
    for slot in obj.material_slots:
        mat = slot.material
        if mat is None or not mat.use_nodes:
            continue
        for node in mat.node_tree.nodes:
            img = getattr(node, "image", None)
            if node.type == "TEX_IMAGE" and img is not None:
                key = os.path.splitext(img.name)[0] if img.name not in texcoord else img.name
                if key in texcoord:
                    uses.append((mat, key))
                    break
    if not uses:
        continue
    sets = {texcoord[k] for _, k in uses}
    if len(sets) != 1:
        sys.exit("%s: its maps use different UV sets %s" % (obj.name, sorted(sets)))
    if os.environ.get("BLENDER_SMOOTH", "0") != "1":
        # aobake's receivers use face normals (spec §6.2); so does this bake
        # unless BLENDER_SMOOTH=1 keeps the imported (interpolated) normals.
        for poly in obj.data.polygons:
            poly.use_smooth = False
        if hasattr(obj.data, "use_auto_smooth"):
            obj.data.use_auto_smooth = False
    uv = obj.data.uv_layers
    index = sets.pop()
    if index >= len(uv):
        sys.exit("%s: no UV set %d (has %d)" % (obj.name, index, len(uv)))
    uv.active_index = index
    uv[index].active_render = True
    for mat, key in uses:
        if key not in targets:
            img = bpy.data.images.new(key + ".cycles", size, size, float_buffer=True)
            img.colorspace_settings.name = "Non-Color"
            targets[key] = img
        node = mat.node_tree.nodes.new("ShaderNodeTexImage")
        node.image = targets[key]
        mat.node_tree.nodes.active = node
    baked.append(obj)

if not baked:
    sys.exit("no mesh object uses an aobake map in %s" % glb_path)
bpy.ops.object.select_all(action="DESELECT")
for obj in baked:
    obj.select_set(True)
bpy.context.view_layer.objects.active = baked[0]
start = time.monotonic()
bpy.ops.object.bake(type="AO", margin=0, use_clear=True)
seconds = time.monotonic() - start

os.makedirs(out_dir, exist_ok=True)
for key, img in targets.items():
    px = np.empty(size * size * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    # Blender's rows start at the bottom (v = 0 in Blender = v = 1 in glTF).
    ao = px.reshape(size, size, 4)[::-1, :, 0]
    write_png16(os.path.join(out_dir, key + ".png"), ao)
print("BAKE_SECONDS %.3f" % seconds, flush=True)
print("OBJECTS %d MAPS %d" % (len(baked), len(targets)), flush=True)
