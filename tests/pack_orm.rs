//! `--pack orm`: occlusion lands in R of the material's metallicRoughness
//! texture (transferred through that texture's own UVs), G and B are kept, and
//! materials whose texture space cannot hold one value per texel keep a
//! separate occlusion texture with a warning.

mod common;

use common::aobake;
use std::path::{Path, PathBuf};

use serde_json::json;

/// A floor and a wall (one mesh, so the wall occludes the floor) laid out side
/// by side in TEXCOORD_0, with a 32² metallicRoughness texture (R 7, G 100, B 50).
fn corner_with_mr_texture(path: &Path) {
    let positions: [[f32; 3]; 8] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 1.0],
        [0.0, 0.0, 1.0],
    ];
    let uvs: [[f32; 2]; 8] = [
        [0.05, 0.05],
        [0.45, 0.05],
        [0.45, 0.95],
        [0.05, 0.95],
        [0.55, 0.05],
        [0.95, 0.05],
        [0.95, 0.95],
        [0.55, 0.95],
    ];
    let indices: [u32; 12] = [0, 3, 2, 0, 2, 1, 4, 5, 6, 4, 6, 7];
    let mut png = Vec::new();
    let img = image::RgbaImage::from_pixel(32, 32, image::Rgba([7, 100, 50, 255]));
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let mut bin: Vec<u8> = Vec::new();
    let mut push = |bytes: &[u8]| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let off = bin.len();
        bin.extend_from_slice(bytes);
        (off, bytes.len())
    };
    let p: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let t: Vec<u8> = uvs.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    let i: Vec<u8> = indices.iter().flat_map(|f| f.to_le_bytes()).collect();
    let (po, pl) = push(&p);
    let (to, tl) = push(&t);
    let (io, il) = push(&i);
    let (go, gl) = push(&png);
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "corner"}],
        "meshes": [{"name": "corner", "primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
        "materials": [{"name": "painted", "pbrMetallicRoughness": {"metallicRoughnessTexture": {"index": 0}, "metallicFactor": 0.5}}],
        "textures": [{"source": 0}],
        "images": [{"bufferView": 3, "mimeType": "image/png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 8, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5125, "count": 12, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": po, "byteLength": pl},
            {"buffer": 0, "byteOffset": to, "byteLength": tl},
            {"buffer": 0, "byteOffset": io, "byteLength": il},
            {"buffer": 0, "byteOffset": go, "byteLength": gl}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    let mut js = serde_json::to_vec(&doc).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    std::fs::write(path, out).unwrap();
}

/// (material JSON, decoded RGBA of its metallicRoughness texture) of the first material.
fn packed_material(glb: &Path) -> (serde_json::Value, image::RgbaImage) {
    let (doc, _, images) = gltf::import(glb).unwrap();
    let m = doc.materials().next().unwrap();
    let mr = m
        .pbr_metallic_roughness()
        .metallic_roughness_texture()
        .expect("an ORM texture");
    let occ = m.occlusion_texture().expect("an occlusion texture");
    assert_eq!(
        occ.texture().index(),
        mr.texture().index(),
        "one ORM texture for both"
    );
    assert_eq!(occ.tex_coord(), mr.tex_coord());
    let data = &images[mr.texture().source().index()];
    assert_eq!(data.format, gltf::image::Format::R8G8B8A8);
    let img = image::RgbaImage::from_raw(data.width, data.height, data.pixels.clone()).unwrap();
    let raw = std::fs::read(glb).unwrap();
    let len = u32::from_le_bytes(raw[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&raw[20..20 + len]).unwrap();
    (json["materials"][0].clone(), img)
}

fn ao_png(path: &Path) -> image::GrayImage {
    image::open(path).unwrap().to_luma8()
}

#[test]
fn occlusion_goes_into_r_of_the_existing_texture_through_its_uvs() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("corner.glb");
    corner_with_mr_texture(&input);
    let out = dir.path().join("out");
    let o = aobake(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "32",
        "--texcoord",
        "0",
        "--max-distance",
        "inf",
        "--pack",
        "orm",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("kept a separate occlusion texture"), "{err}");
    let (mat, img) = packed_material(&out.join("corner.baked.glb"));
    assert_eq!(
        mat["pbrMetallicRoughness"]["metallicFactor"], 0.5,
        "factors kept"
    );
    // Bake UVs = the texture's UVs at the same size: the transfer is the identity,
    // so R is the 8-bit map, and G, B are untouched.
    let ao = ao_png(&out.join("corner.ao.png"));
    assert_eq!(img.dimensions(), ao.dimensions());
    let mut occluded = 0;
    for (x, y, px) in img.enumerate_pixels() {
        let a = ao.get_pixel(x, y)[0];
        assert!(
            px[0].abs_diff(a) <= 1,
            "texel ({x}, {y}): R {} vs map {a}",
            px[0]
        );
        assert_eq!(
            (px[1], px[2], px[3]),
            (100, 50, 255),
            "G, B, A kept at ({x}, {y})"
        );
        occluded += (a < 200) as usize;
    }
    assert!(
        occluded > 20,
        "the wall occludes the floor: {occluded} dark texels"
    );
}

#[test]
fn materials_without_a_texture_get_an_orm_image_and_keep_their_factors() {
    let dir = tempfile::tempdir().unwrap();
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cornell-box/cornell-box.glb");
    let out = dir.path().join("out");
    let o = aobake(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "32",
        "--occluders",
        "scene",
        "--pack",
        "orm",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (mat, img) = packed_material(&out.join("cornell-box.baked.glb"));
    assert_eq!(mat["pbrMetallicRoughness"]["metallicFactor"], 0);
    assert_eq!(mat["pbrMetallicRoughness"]["roughnessFactor"], 0.99);
    let ao = ao_png(&out.join(format!("{}.ao.png", "floor_1")));
    for (x, y, px) in img.enumerate_pixels() {
        assert_eq!(px[0], ao.get_pixel(x, y)[0], "R is the map at ({x}, {y})");
        assert_eq!(
            (px[1], px[2]),
            (255, 255),
            "G = B = 1 leave the factors as they were"
        );
    }
}

#[test]
fn overlapping_texture_space_keeps_a_separate_occlusion_texture() {
    let helmet: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets/damaged-helmet/DamagedHelmet.glb");
    let dir = tempfile::tempdir().unwrap();
    let o = aobake(&[
        "bake",
        helmet.to_str().unwrap(),
        "-o",
        dir.path().to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "64",
        "--pack",
        "orm",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("kept a separate occlusion texture") && err.contains("overlap"),
        "{err}"
    );
    let (doc, _, _) = gltf::import(dir.path().join("DamagedHelmet.baked.glb")).unwrap();
    let m = doc.materials().next().unwrap();
    let mr = m
        .pbr_metallic_roughness()
        .metallic_roughness_texture()
        .unwrap();
    let occ = m.occlusion_texture().unwrap();
    assert_eq!(
        mr.texture().index(),
        1,
        "the original metallicRoughness texture is kept"
    );
    assert_ne!(occ.texture().index(), mr.texture().index());
}
