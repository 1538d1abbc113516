//! Tests of [`super::write_baked_glb`] on real assets: the output is re-opened with `gltf::import`.
//! Set `AOBAKE_KEEP_GLB=<dir>` to keep every output there (e.g. to run the Khronos validator on them).

use super::*;
use std::path::Path;

/// A file of the shared test assets (`shared/` lies beside the repository).
pub(super) fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets")
        .join(rel)
}

/// An RGB PNG (R = G = B) with a deterministic pattern.
pub(super) fn map_png(w: u32, h: u32, seed: u32) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let v = ((x * 7 + y * 13 + seed * 31) % 256) as u8;
        image::Rgb([v, v, v])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

type Imported = (
    gltf::Document,
    Vec<gltf::buffer::Data>,
    Vec<gltf::image::Data>,
);

pub(super) fn import(p: &Path) -> Imported {
    gltf::import(p).unwrap_or_else(|e| panic!("gltf::import {}: {e}", p.display()))
}

/// Runs the bake into a fresh tempdir; returns (tempdir, output path, summary).
pub(super) fn bake(input: &Path, meshes: &[BakedMesh]) -> (tempfile::TempDir, PathBuf, GlbSummary) {
    let dir = tempfile::tempdir().unwrap();
    let stem = input.file_stem().unwrap().to_string_lossy();
    let out = dir.path().join(format!("{stem}.baked.glb"));
    let summary = write_baked_glb(input, meshes, &out).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(summary.bytes, std::fs::metadata(&out).unwrap().len());
    if let Ok(keep) = std::env::var("AOBAKE_KEEP_GLB") {
        std::fs::create_dir_all(&keep).unwrap();
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let name = format!("{}-{n}.glb", stem);
        std::fs::copy(&out, Path::new(&keep).join(name)).unwrap();
    }
    (dir, out, summary)
}

/// The JSON of a GLB file.
pub(super) fn glb_json(p: &Path) -> Value {
    let bytes = std::fs::read(p).unwrap();
    serde_json::from_slice(parse_glb(&bytes).unwrap().0).unwrap()
}

pub(super) fn positions(d: &Imported, mesh: usize, prim: usize) -> Vec<[f32; 3]> {
    let p =
        d.0.meshes()
            .nth(mesh)
            .unwrap()
            .primitives()
            .nth(prim)
            .unwrap();
    p.reader(|b| Some(&d.1[b.index()]))
        .read_positions()
        .unwrap()
        .collect()
}

/// Checks that the occlusion texture of `prim` uses `set` and holds exactly `png`.
pub(super) fn check_occlusion(d: &Imported, prim: &gltf::Primitive, set: u32, png: &[u8]) {
    let occ = prim
        .material()
        .occlusion_texture()
        .expect("occlusionTexture");
    assert_eq!(occ.tex_coord(), set);
    assert_eq!(occ.strength(), 1.0);
    let tex = occ.texture();
    assert_eq!(
        tex.sampler().min_filter(),
        Some(gltf::texture::MinFilter::LinearMipmapLinear)
    );
    assert_eq!(
        tex.sampler().wrap_s(),
        gltf::texture::WrappingMode::ClampToEdge
    );
    let gltf::image::Source::View { view, mime_type } = tex.source().source() else {
        panic!("map not embedded")
    };
    assert_eq!(mime_type, "image/png");
    assert_eq!(&d.1[0][view.offset()..view.offset() + view.length()], png);
    let decoded = &d.2[tex.source().index()];
    assert_eq!(
        decoded.pixels,
        image::load_from_memory(png).unwrap().into_rgb8().into_raw()
    );
}

/// Counts of the top-level arrays of a glTF JSON.
pub(super) fn count(j: &Value, key: &str) -> usize {
    j.get(key).and_then(Value::as_array).map_or(0, Vec::len)
}

/// A mesh with one baked primitive.
pub(super) fn one(
    mesh: usize,
    map_png: Vec<u8>,
    name: &str,
    primitive: usize,
    uv: PrimitiveUv,
) -> BakedMesh {
    BakedMesh {
        mesh,
        map_png,
        map_name: name.into(),
        orm: None,
        bent: None,
        instances: Vec::new(),
        primitives: vec![BakedPrimitive {
            primitive,
            uv,
            vertex_ao: None,
            pack: None,
        }],
    }
}

pub(super) fn unwrapped_identity_plus(
    n: usize,
    dups: &[u32],
    tris: &[u32],
) -> (Vec<u32>, Vec<[f32; 2]>) {
    let xref: Vec<u32> = (0..n as u32).chain(dups.iter().copied()).collect();
    let uvs = (0..xref.len())
        .map(|v| [(v % 97) as f32 / 97.0, (v % 89) as f32 / 89.0])
        .collect();
    assert!(tris.iter().all(|&i| (i as usize) < xref.len()));
    (xref, uvs)
}

#[test]
fn duck_unwrapped_adds_uv_set_and_occlusion() {
    let input = asset("duck/Duck.glb");
    let orig = import(&input);
    let orig_json = glb_json(&input);
    let prim0 = orig.0.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim0.reader(|b| Some(&orig.1[b.index()]));
    let pos = positions(&orig, 0, 0);
    let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
    let uv0: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
    let n = pos.len() as u32;
    let mut indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    indices.extend([n, n + 1, n + 2]);
    let (xref, uvs) = unwrapped_identity_plus(pos.len(), &[0, 5, 17], &indices);
    let png = map_png(64, 32, 1);
    let baked = BakedMesh {
        mesh: 0,
        map_png: png.clone(),
        map_name: "Duck.ao".into(),
        orm: None,
        bent: None,
        instances: Vec::new(),
        primitives: vec![BakedPrimitive {
            primitive: 0,
            vertex_ao: None,
            pack: None,
            uv: PrimitiveUv::Unwrapped {
                xref: xref.clone(),
                uvs: uvs.clone(),
                indices: indices.clone(),
            },
        }],
    };
    let (_dir, out, summary) = bake(&input, &[baked]);
    assert_eq!(summary.texcoord_sets, vec![(0, 1)]);
    assert_eq!(summary.split_materials, 0);

    let d = import(&out);
    let prim = d.0.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.mode(), gltf::mesh::Mode::Triangles);
    let r = prim.reader(|b| Some(&d.1[b.index()]));
    assert_eq!(
        r.read_tex_coords(1).unwrap().into_f32().collect::<Vec<_>>(),
        uvs
    );
    let gathered = |src: &[[f32; 3]]| xref.iter().map(|&x| src[x as usize]).collect::<Vec<_>>();
    assert_eq!(
        r.read_positions().unwrap().collect::<Vec<_>>(),
        gathered(&pos)
    );
    assert_eq!(
        r.read_normals().unwrap().collect::<Vec<_>>(),
        gathered(&normals)
    );
    let uv0_new: Vec<[f32; 2]> = r.read_tex_coords(0).unwrap().into_f32().collect();
    assert_eq!(
        uv0_new,
        xref.iter().map(|&x| uv0[x as usize]).collect::<Vec<_>>()
    );
    assert_eq!(
        r.read_indices().unwrap().into_u32().collect::<Vec<_>>(),
        indices
    );
    let bb = prim.bounding_box();
    let lo = gathered(&pos).iter().fold([f32::MAX; 3], |a, p| {
        [a[0].min(p[0]), a[1].min(p[1]), a[2].min(p[2])]
    });
    assert_eq!(bb.min, lo);
    check_occlusion(&d, &prim, 1, &png);
    // The base colour texture is still there and still decodes to the same pixels.
    let base = prim
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
        .unwrap();
    assert_eq!(base.texture().source().index(), 0);
    assert_eq!(d.2[0].pixels, orig.2[0].pixels);

    // Nothing lost: untouched objects are equal as JSON, counts grow only by what the bake adds.
    let j = glb_json(&out);
    assert_eq!(j["nodes"], orig_json["nodes"]);
    assert_eq!(j["scenes"], orig_json["scenes"]);
    assert_eq!(j["cameras"], orig_json["cameras"]);
    assert_eq!(j["asset"], orig_json["asset"]);
    assert_eq!(j["samplers"][0], orig_json["samplers"][0]);
    assert_eq!(
        j["materials"][0]["extras"],
        orig_json["materials"][0]["extras"]
    );
    assert_eq!(
        j["materials"][0]["pbrMetallicRoughness"],
        orig_json["materials"][0]["pbrMetallicRoughness"]
    );
    let added = [
        ("nodes", 0),
        ("meshes", 0),
        ("materials", 0),
        ("textures", 1),
        ("images", 1),
        ("samplers", 1),
    ];
    for (key, added) in added {
        assert_eq!(count(&j, key), count(&orig_json, key) + added, "{key}");
    }
    // 3 attributes + TEXCOORD_1 + indices.
    assert_eq!(count(&j, "accessors"), count(&orig_json, "accessors") + 5);
    assert_eq!(j["buffers"], json!([{"byteLength": d.1[0].len()}]));
    assert_eq!(j["images"][1]["name"], "Duck.ao");
}

#[test]
fn box_textured_existing_set_keeps_geometry() {
    let input = asset("box-textured/BoxTextured.glb");
    let orig_json = glb_json(&input);
    let png = map_png(16, 16, 2);
    let baked = BakedMesh {
        mesh: 0,
        map_png: png.clone(),
        map_name: "BoxTextured.ao".into(),
        orm: None,
        bent: None,
        instances: Vec::new(),
        primitives: vec![BakedPrimitive {
            primitive: 0,
            vertex_ao: None,
            pack: None,
            uv: PrimitiveUv::Existing { set: 0 },
        }],
    };
    let (_dir, out, summary) = bake(&input, &[baked]);
    assert_eq!(summary.texcoord_sets, vec![(0, 0)]);
    let j = glb_json(&out);
    let (p, op) = (
        &j["meshes"][0]["primitives"][0],
        &orig_json["meshes"][0]["primitives"][0],
    );
    assert_eq!(p["attributes"], op["attributes"]);
    assert_eq!(p["indices"], op["indices"]);
    assert_eq!(j["accessors"], orig_json["accessors"]);
    let d = import(&out);
    let prim = d.0.meshes().next().unwrap().primitives().next().unwrap();
    check_occlusion(&d, &prim, 0, &png);
    assert_eq!(positions(&d, 0, 0), positions(&import(&input), 0, 0));
}

#[test]
fn uv2_box_unwrapped_uses_set_2_and_existing_set_1() {
    let input = asset("uv2-box-texcoords/box-texcoords-uv2.glb");
    let orig = import(&input);
    let pos = positions(&orig, 0, 0);
    let quads = (0..pos.len() as u32 / 4).map(|q| q * 4);
    let indices: Vec<u32> = quads
        .flat_map(|q| [q, q + 1, q + 2, q, q + 2, q + 3])
        .collect();
    let (xref, uvs) = unwrapped_identity_plus(pos.len(), &[3], &indices);
    let png = map_png(8, 8, 3);
    let mesh = |uv| BakedMesh {
        mesh: 0,
        map_png: png.clone(),
        map_name: "Cube.ao".into(),
        orm: None,
        bent: None,
        instances: Vec::new(),
        primitives: vec![BakedPrimitive {
            primitive: 0,
            uv,
            vertex_ao: None,
            pack: None,
        }],
    };
    let (_dir, out, summary) = bake(
        &input,
        &[mesh(PrimitiveUv::Unwrapped {
            xref,
            uvs: uvs.clone(),
            indices,
        })],
    );
    assert_eq!(summary.texcoord_sets, vec![(0, 2)]);
    let d = import(&out);
    let prim = d.0.meshes().next().unwrap().primitives().next().unwrap();
    let r = prim.reader(|b| Some(&d.1[b.index()]));
    assert_eq!(
        r.read_tex_coords(2).unwrap().into_f32().collect::<Vec<_>>(),
        uvs
    );
    check_occlusion(&d, &prim, 2, &png);
    let mr = prim
        .material()
        .pbr_metallic_roughness()
        .metallic_roughness_texture()
        .unwrap();
    assert_eq!(mr.tex_coord(), 1);

    let (_dir, out, summary) = bake(&input, &[mesh(PrimitiveUv::Existing { set: 1 })]);
    assert_eq!(summary.texcoord_sets, vec![(0, 1)]);
    let d = import(&out);
    check_occlusion(
        &d,
        &d.0.meshes().next().unwrap().primitives().next().unwrap(),
        1,
        &png,
    );
}

#[test]
fn external_image_is_embedded() {
    let input = asset("uv2-box-texcoords/original/boxTexcoords.gltf");
    let baked = BakedMesh {
        mesh: 0,
        map_png: map_png(4, 4, 4),
        map_name: "boxTexcoords.ao".into(),
        orm: None,
        bent: None,
        instances: Vec::new(),
        primitives: vec![BakedPrimitive {
            primitive: 0,
            vertex_ao: None,
            pack: None,
            uv: PrimitiveUv::Existing { set: 0 },
        }],
    };
    let (_dir, out, _) = bake(&input, &[baked]);
    let j = glb_json(&out);
    let img = &j["images"][0];
    assert!(img.get("uri").is_none(), "{img}");
    assert_eq!(img["mimeType"], "image/png");
    let d = import(&out);
    let view =
        d.0.views()
            .nth(img["bufferView"].as_u64().unwrap() as usize)
            .unwrap();
    let png = std::fs::read(input.with_file_name("texture.png")).unwrap();
    assert_eq!(
        &d.1[0][view.offset()..view.offset() + view.length()],
        &png[..]
    );
    assert_eq!(count(&j, "buffers"), 1);
    assert_eq!(d.2[0].pixels, import(&input).2[0].pixels);
}

#[test]
fn gltf_with_external_bin_and_no_material() {
    let input = asset(
        "bad-input/assimp-gltf2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_06.gltf",
    );
    let pos = positions(&import(&input), 0, 0);
    let indices: Vec<u32> = (0..pos.len() as u32).chain([6, 1, 0]).collect();
    let (xref, uvs) = unwrapped_identity_plus(pos.len(), &[2], &indices);
    let png = map_png(8, 8, 5);
    let uv = PrimitiveUv::Unwrapped {
        xref: xref.clone(),
        uvs,
        indices,
    };
    let (_dir, out, summary) = bake(&input, &[one(0, png.clone(), "Mode06.ao", 0, uv)]);
    assert_eq!(summary.texcoord_sets, vec![(0, 0)]);
    assert_eq!(summary.split_materials, 0);
    let d = import(&out);
    let prim = d.0.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.material().index(), Some(0));
    assert_eq!(prim.material().name(), Some("default (baked Mode06.ao)"));
    check_occlusion(&d, &prim, 0, &png);
    assert_eq!(
        positions(&d, 0, 0),
        xref.iter().map(|&x| pos[x as usize]).collect::<Vec<_>>()
    );
    assert_eq!(
        glb_json(&out)["buffers"],
        json!([{"byteLength": d.1[0].len()}])
    );
}

/// A .gltf in a tempdir: two meshes over Mode_06's positions, both using material 0;
/// mesh 0 has two primitives. The buffer's file name has a space (percent-encoded uri).
pub(super) fn shared_material_gltf(dir: &Path) -> PathBuf {
    let bin = asset(
        "bad-input/assimp-gltf2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_06.bin",
    );
    std::fs::copy(bin, dir.join("my bin.bin")).unwrap();
    let prim = json!({"attributes": {"POSITION": 0}, "material": 0, "extras": {"keep": true}});
    let j = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["VENDOR_thing"],
        "buffers": [{"uri": "my%20bin.bin", "byteLength": 72}],
        "bufferViews": [{"buffer": 0, "byteLength": 72}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3",
                       "min": [-0.5, -0.5, 0.0], "max": [0.5, 0.5, 0.0]}],
        "materials": [{"name": "Red", "pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]},
                       "extensions": {"VENDOR_thing": {"x": 1}}}],
        "meshes": [{"primitives": [prim, prim]}, {"primitives": [prim]}],
        "nodes": [{"mesh": 0}, {"mesh": 1, "translation": [2, 0, 0]}],
        "scenes": [{"nodes": [0, 1]}],
        "scene": 0
    });
    let p = dir.join("shared.gltf");
    std::fs::write(&p, serde_json::to_vec_pretty(&j).unwrap()).unwrap();
    p
}

pub(super) fn unwrapped6() -> PrimitiveUv {
    let (xref, uvs) = unwrapped_identity_plus(6, &[0], &[0, 1, 2, 3, 4, 5, 6, 1, 2]);
    PrimitiveUv::Unwrapped {
        xref,
        uvs,
        indices: vec![0, 1, 2, 3, 4, 5, 6, 1, 2],
    }
}

#[test]
fn material_shared_with_other_mesh_is_split_once() {
    let src = tempfile::tempdir().unwrap();
    let input = shared_material_gltf(src.path());
    let png = map_png(8, 8, 6);
    let prims = (0..2)
        .map(|p| BakedPrimitive {
            primitive: p,
            vertex_ao: None,
            pack: None,
            uv: unwrapped6(),
        })
        .collect();
    let baked = BakedMesh {
        mesh: 0,
        map_png: png.clone(),
        map_name: "m0.ao".into(),
        orm: None,
        bent: None,
        instances: Vec::new(),
        primitives: prims,
    };
    let (_dir, out, summary) = bake(&input, &[baked]);
    assert_eq!(summary.split_materials, 1);
    let j = glb_json(&out);
    assert_eq!(count(&j, "materials"), 2);
    assert_eq!(
        j["materials"][0],
        json!({"name": "Red", "pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]},
                                         "extensions": {"VENDOR_thing": {"x": 1}}})
    );
    assert_eq!(j["materials"][1]["name"], "Red (baked m0.ao)");
    assert_eq!(
        j["materials"][1]["extensions"],
        j["materials"][0]["extensions"]
    );
    assert_eq!(j["meshes"][0]["primitives"][0]["material"], 1);
    assert_eq!(j["meshes"][0]["primitives"][1]["material"], 1);
    assert_eq!(
        j["meshes"][0]["primitives"][1]["extras"],
        json!({"keep": true})
    );
    let untouched = json!({"attributes": {"POSITION": 0}, "material": 0, "extras": {"keep": true}});
    assert_eq!(j["meshes"][1]["primitives"][0], untouched);
    assert_eq!(j["extensionsUsed"], json!(["VENDOR_thing"]));
    let d = import(&out);
    let mesh0 = d.0.meshes().next().unwrap();
    for prim in mesh0.primitives() {
        check_occlusion(&d, &prim, 0, &png);
    }
    assert!(d
        .0
        .meshes()
        .nth(1)
        .unwrap()
        .primitives()
        .next()
        .unwrap()
        .material()
        .occlusion_texture()
        .is_none());

    // Baking both meshes: each gets its own map; material 0 is used by both, so both clone it.
    let m1 = one(1, map_png(4, 4, 7), "m1.ao", 0, unwrapped6());
    let m0 = one(0, png, "m0.ao", 0, unwrapped6());
    let (_dir, out, summary) = bake(&input, &[m0, m1]);
    assert_eq!(summary.split_materials, 2); // mesh 0 primitive 1 (unbaked) still uses material 0
    let j = glb_json(&out);
    assert_eq!(j["meshes"][0]["primitives"][1]["material"], 0);
    assert_eq!(j["meshes"][1]["primitives"][0]["material"], 2);
    assert_eq!(
        j["materials"][2]["occlusionTexture"],
        json!({"index": 1, "texCoord": 0})
    );
    assert!(j["materials"][0].get("occlusionTexture").is_none());
}
