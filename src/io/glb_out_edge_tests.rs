//! Tests of the baked glTF's writer on awkward inputs and failures:
//! strided, sparse and morphed primitives, texture-coordinate gaps, and the
//! errors of truncated, missing or broken files (each naming the file and
//! leaving nothing half-written). Split from `glb_out_tests.rs`, whose
//! helpers they share, to keep each file under 600 lines.

use super::tests::*;
use super::*;
use base64::Engine as _;
use std::path::Path;

/// Interleaved positions (stride 16) with normalized u8 RGB colours (3-byte elements), a
/// triangle strip, a sparse morph target without bufferView, all in a data-URI buffer.
#[test]
fn strided_sparse_morph_strip_primitive() {
    let pos = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.5],
    ];
    let mut buf = Vec::new();
    for (i, p) in pos.iter().enumerate() {
        buf.extend(p.iter().flat_map(|f| f.to_le_bytes()));
        buf.extend([i as u8 * 60, 100, 200, 0]);
    }
    buf.extend([0u8, 0, 1, 0, 2, 0, 3, 0]); // strip indices (u16), at 64
    buf.extend([2u8, 0, 0, 0]); // sparse index (u8), at 72
    buf.extend([0.0f32, 0.0, 1.0].iter().flat_map(|f| f.to_le_bytes())); // sparse value, at 76
    let b64 = base64::engine::general_purpose::STANDARD.encode(&buf);
    let uri = format!("data:application/octet-stream;base64,{b64}");
    let j = json!({
        "asset": {"version": "2.0"},
        "buffers": [{"uri": uri, "byteLength": buf.len()}],
        "bufferViews": [{"buffer": 0, "byteLength": 64, "byteStride": 16},
                        {"buffer": 0, "byteOffset": 64, "byteLength": 8},
                        {"buffer": 0, "byteOffset": 72, "byteLength": 16}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0.5]},
            {"bufferView": 0, "byteOffset": 12, "componentType": 5121, "normalized": true, "count": 4, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5123, "count": 4, "type": "SCALAR"},
            {"componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 1],
             "sparse": {"count": 1, "indices": {"bufferView": 2, "componentType": 5121},
                        "values": {"bufferView": 2, "byteOffset": 4}}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "indices": 2, "mode": 5,
                                    "targets": [{"POSITION": 3}]}], "weights": [0.5]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0
    });
    let src = tempfile::tempdir().unwrap();
    let input = src.path().join("strip.gltf");
    std::fs::write(&input, serde_json::to_vec(&j).unwrap()).unwrap();
    let xref = vec![0, 1, 2, 3, 2];
    let uvs: Vec<[f32; 2]> = vec![[0.0, 0.0], [0.5, 0.0], [0.0, 0.5], [0.5, 0.5], [1.0, 1.0]];
    let indices = vec![0, 1, 2, 4, 1, 3];
    let uv = PrimitiveUv::Unwrapped {
        xref: xref.clone(),
        uvs: uvs.clone(),
        indices: indices.clone(),
    };
    let (_dir, out, _) = bake(&input, &[one(0, map_png(4, 4, 8), "strip.ao", 0, uv)]);
    let d = import(&out);
    let prim = d.0.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.mode(), gltf::mesh::Mode::Triangles);
    let r = prim.reader(|b| Some(&d.1[b.index()]));
    let gathered: Vec<[f32; 3]> = xref.iter().map(|&x| pos[x as usize]).collect();
    assert_eq!(r.read_positions().unwrap().collect::<Vec<_>>(), gathered);
    let colors: Vec<[u8; 3]> = r.read_colors(0).unwrap().into_rgb_u8().collect();
    assert_eq!(
        colors,
        xref.iter()
            .map(|&x| [x as u8 * 60, 100, 200])
            .collect::<Vec<_>>()
    );
    let (morph, _, _) = r.read_morph_targets().next().unwrap();
    let morph: Vec<[f32; 3]> = morph.unwrap().collect();
    assert_eq!(
        morph,
        vec![
            [0.0; 3],
            [0.0; 3],
            [0.0, 0.0, 1.0],
            [0.0; 3],
            [0.0, 0.0, 1.0]
        ]
    );
    assert_eq!(
        r.read_indices().unwrap().into_u32().collect::<Vec<_>>(),
        indices
    );
    assert_eq!(
        r.read_tex_coords(0).unwrap().into_f32().collect::<Vec<_>>(),
        uvs
    );
    let j = glb_json(&out);
    let prim_json = &j["meshes"][0]["primitives"][0];
    let color_acc = &j["accessors"][prim_json["attributes"]["COLOR_0"].as_u64().unwrap() as usize];
    assert_eq!(color_acc["normalized"], true);
    assert_eq!(
        j["bufferViews"][color_acc["bufferView"].as_u64().unwrap() as usize]["byteStride"],
        4
    );
    let target = &j["accessors"][prim_json["targets"][0]["POSITION"].as_u64().unwrap() as usize];
    assert_eq!(
        (&target["min"], &target["max"]),
        (&json!([0.0, 0.0, 0.0]), &json!([0.0, 0.0, 1.0]))
    );
    assert!(target.get("sparse").is_none());
    assert_eq!(j["meshes"][0]["weights"], json!([0.5]));
}

fn assert_empty(dir: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

fn duck_existing() -> BakedMesh {
    one(
        0,
        map_png(4, 4, 9),
        "x.ao",
        0,
        PrimitiveUv::Existing { set: 0 },
    )
}

#[test]
fn truncated_glb_is_an_error_naming_the_file() {
    let bytes = std::fs::read(asset("duck/Duck.glb")).unwrap();
    let src = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let mut chunk_too_long = bytes.clone();
    chunk_too_long[12..16].copy_from_slice(&(bytes.len() as u32).to_le_bytes());
    let cases = [
        ("half.glb", &bytes[..bytes.len() / 2]),
        ("tiny.glb", &bytes[..7]),
        ("chunk.glb", &chunk_too_long[..]),
    ];
    for (name, data) in cases {
        let input = src.path().join(name);
        std::fs::write(&input, data).unwrap();
        let err =
            write_baked_glb(&input, &[duck_existing()], &out.path().join("o.glb")).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, GlbError::Invalid { .. }), "{msg}");
        assert!(
            msg.contains("truncated GLB") && msg.ends_with(&input.display().to_string()),
            "{msg}"
        );
    }
    assert_empty(out.path());
}

#[test]
fn missing_external_buffer_is_an_error_naming_the_file() {
    let src = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let gltf = asset(
        "bad-input/assimp-gltf2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_06.gltf",
    );
    let input = src.path().join("Mesh_PrimitiveMode_06.gltf");
    std::fs::copy(gltf, &input).unwrap();
    let err = write_baked_glb(&input, &[], &out.path().join("o.glb")).unwrap_err();
    let bin = src.path().join("Mesh_PrimitiveMode_06.bin");
    assert_eq!(
        err.to_string(),
        format!("cannot read buffer 0 (file not found): {}", bin.display())
    );
    assert_empty(out.path());
}

#[test]
fn bad_indices_are_errors_not_panics() {
    let src = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let input = shared_material_gltf(src.path());
    let o = out.path().join("o.glb");
    let run = |meshes: &[BakedMesh], input: &Path| write_baked_glb(input, meshes, &o).unwrap_err();
    let m = |mesh, primitive, uv| one(mesh, map_png(2, 2, 0), "e", primitive, uv);
    let bad_xref = PrimitiveUv::Unwrapped {
        xref: vec![0, 1, 6],
        uvs: vec![[0.0; 2]; 3],
        indices: vec![0, 1, 2],
    };
    let bad_index = PrimitiveUv::Unwrapped {
        xref: vec![0, 1, 2],
        uvs: vec![[0.0; 2]; 3],
        indices: vec![0, 1, 3],
    };
    for (meshes, what) in [
        (vec![m(5, 0, unwrapped6())], "meshes[5] does not exist"),
        (
            vec![m(0, 2, unwrapped6())],
            "meshes[0].primitives[2] does not exist",
        ),
        (vec![m(0, 0, bad_xref)], "xref vertex 6 is out of range"),
        (vec![m(0, 0, bad_index)], "index 3 is out of range"),
        (
            vec![m(0, 0, PrimitiveUv::Existing { set: 0 })],
            "has no TEXCOORD_0",
        ),
        (
            vec![m(0, 0, unwrapped6()), m(0, 1, unwrapped6())],
            "mesh 0 is listed twice",
        ),
    ] {
        let msg = run(&meshes, &input).to_string();
        assert!(
            msg.contains(what) && msg.ends_with(&input.display().to_string()),
            "{msg}"
        );
    }
    // Out-of-range indices inside the document.
    let text = std::fs::read_to_string(&input).unwrap();
    const VIEW_72: &str = "\"byteLength\": 72\n    }\n  ],\n  \"accessors";
    let view_80 = VIEW_72.replace("72", "80");
    for (from, to, what) in [
        (
            "\"POSITION\": 0",
            "\"POSITION\": 9",
            "accessors[9] does not exist",
        ),
        (
            "\"material\": 0",
            "\"material\": 4",
            "materials[4] does not exist",
        ),
        (
            "\"bufferView\": 0",
            "\"bufferView\": 3",
            "bufferViews[3] does not exist",
        ),
        (VIEW_72, view_80.as_str(), "runs past the end of buffer 0"),
        (
            "\"count\": 6",
            "\"count\": 7",
            "runs past the end of bufferViews[0]",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let bad = src.path().join("bad.gltf");
        std::fs::write(&bad, text.replacen(from, to, 1)).unwrap();
        let msg = run(&[m(0, 0, unwrapped6())], &bad).to_string();
        assert!(
            msg.contains(what) && msg.ends_with(&bad.display().to_string()),
            "{msg}"
        );
    }
    assert_empty(out.path());
}

#[test]
fn output_replaces_existing_file_and_reports_unwritable_dir() {
    let input = asset("duck/Duck.glb");
    let out = tempfile::tempdir().unwrap();
    let o = out.path().join("Duck.baked.glb");
    std::fs::write(&o, b"old").unwrap();
    let s = write_baked_glb(&input, &[duck_existing()], &o).unwrap();
    assert_eq!(std::fs::metadata(&o).unwrap().len(), s.bytes);
    let names: Vec<_> = std::fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("Duck.baked.glb")]);
    let missing = out.path().join("no/such/dir/x.glb");
    let err = write_baked_glb(&input, &[duck_existing()], &missing).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "cannot write output (file not found): {}",
            missing.display()
        )
    );
}

/// Data-URI buffer and image; meshes with TEXCOORD_1 but no TEXCOORD_0. Mesh 1 gets a second
/// primitive (mesh 0's) so its primitives use sets {0} and {1}: the bake set is 2, and each
/// primitive's missing lower set is filled with the bake UVs to keep the sets contiguous.
#[test]
fn texcoord_gaps_are_filled_and_data_uri_image_embedded() {
    let src = asset("bad-input/assimp-gltf2/issue_3269/texcoord_crash.gltf");
    let mut j: Value = serde_json::from_slice(&std::fs::read(src).unwrap()).unwrap();
    let extra = j["meshes"][0]["primitives"][0].clone();
    j["meshes"][1]["primitives"]
        .as_array_mut()
        .unwrap()
        .push(extra);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("gaps.gltf");
    std::fs::write(&input, serde_json::to_vec(&j).unwrap()).unwrap();
    let quad = |n: usize| {
        let (xref, uvs) = unwrapped_identity_plus(n, &[1], &[0, 1, 2, 4, 2, 3]);
        PrimitiveUv::Unwrapped {
            xref,
            uvs,
            indices: vec![0, 1, 2, 4, 2, 3],
        }
    };
    let bm = |mesh, prims: usize| BakedMesh {
        mesh,
        map_png: map_png(4, 4, mesh as u32),
        map_name: format!("m{mesh}.ao"),
        orm: None,
        bent: None,
        instances: Vec::new(),
        primitives: (0..prims)
            .map(|p| BakedPrimitive {
                primitive: p,
                vertex_ao: None,
                pack: None,
                uv: quad(4),
            })
            .collect(),
    };
    let (_dir, out, summary) = bake(&input, &[bm(1, 2), bm(0, 1), bm(3, 1)]);
    assert_eq!(summary.texcoord_sets, vec![(1, 2), (0, 0), (3, 0)]);
    assert_eq!(summary.split_materials, 2); // TopRightMat: mesh 0 and mesh 1 both use it: each clones it
    let o = glb_json(&out);
    let attrs = |m: usize, p: usize| o["meshes"][m]["primitives"][p]["attributes"].clone();
    let (a, b) = (attrs(1, 0), attrs(1, 1));
    assert_eq!(a["TEXCOORD_1"], a["TEXCOORD_2"]);
    assert_eq!(b["TEXCOORD_0"], b["TEXCOORD_2"]);
    assert_ne!(b["TEXCOORD_1"], b["TEXCOORD_2"]);
    assert!(attrs(0, 0)["TEXCOORD_0"].is_u64() && attrs(0, 0)["TEXCOORD_1"].is_u64());
    assert!(o["images"][0].get("uri").is_none());
    assert_eq!(o["images"][0]["mimeType"], "image/png");
    let d = import(&out);
    for (m, set) in [(1, 2), (0, 0), (3, 0)] {
        for prim in d.0.meshes().nth(m).unwrap().primitives() {
            assert_eq!(
                prim.material().occlusion_texture().unwrap().tex_coord(),
                set
            );
        }
    }
    assert_eq!(d.2[0].pixels, import(&input).2[0].pixels);
}
