//! Valid but extreme inputs that must bake (issue 15): node hierarchies tens
//! of thousands deep, thousands of tiny meshes, one big mesh, sparse
//! accessors, `KHR_mesh_quantization`; and the compressed-geometry
//! extensions the loader does not decode, refused by name with nothing
//! written.

mod common;

use std::path::Path;

use aobake::stages::load;
use base64::Engine;
use common::{aobake, stderr};

/// A glTF JSON file under construction: one buffer (a data URI), its views
/// and accessors, meshes, nodes.
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
    meshes: Vec<String>,
    nodes: Vec<String>,
    roots: Vec<usize>,
    required: Vec<&'static str>,
}

impl Doc {
    /// Appends `bytes` as a new buffer view (4-byte aligned); its index.
    fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let off = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let stride = stride
            .map(|s| format!(r#","byteStride":{s}"#))
            .unwrap_or_default();
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{off},"byteLength":{}{stride}}}"#,
            bytes.len()
        ));
        self.views.len() - 1
    }

    /// Adds an accessor from its JSON fields; its index.
    fn accessor(&mut self, fields: String) -> usize {
        self.accessors.push(format!("{{{fields}}}"));
        self.accessors.len() - 1
    }

    /// Float VEC3 positions; the accessor index.
    fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let v = self.view(&bytes, None);
        let (lo, hi) = bounds(p);
        self.accessor(format!(
            r#""bufferView":{v},"componentType":5126,"count":{},"type":"VEC3","min":{lo:?},"max":{hi:?}"#,
            p.len()
        ))
    }

    /// u32 indices; the accessor index.
    fn indices(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|c| c.to_le_bytes()).collect();
        let v = self.view(&bytes, None);
        self.accessor(format!(
            r#""bufferView":{v},"componentType":5125,"count":{},"type":"SCALAR""#,
            i.len()
        ))
    }

    /// A mesh of one primitive with these attribute accessors; its index.
    fn mesh(&mut self, attributes: &str, indices: Option<usize>) -> usize {
        let idx = indices
            .map(|i| format!(r#","indices":{i}"#))
            .unwrap_or_default();
        self.meshes.push(format!(
            r#"{{"primitives":[{{"attributes":{{{attributes}}}{idx}}}]}}"#
        ));
        self.meshes.len() - 1
    }

    /// A node from its JSON fields; its index.
    fn node(&mut self, fields: String) -> usize {
        self.nodes.push(format!("{{{fields}}}"));
        self.nodes.len() - 1
    }

    fn write(&self, path: &Path) {
        let uri = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        let used: Vec<String> = self.required.iter().map(|e| format!("{e:?}")).collect();
        let ext = if used.is_empty() {
            String::new()
        } else {
            format!(
                r#""extensionsUsed":[{0}],"extensionsRequired":[{0}],"#,
                used.join(",")
            )
        };
        let roots: Vec<String> = self.roots.iter().map(|r| r.to_string()).collect();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},{ext}"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],"meshes":[{}],"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{uri}"}}]}}"#,
            roots.join(","),
            self.nodes.join(","),
            self.meshes.join(","),
            self.accessors.join(","),
            self.views.join(","),
            self.bin.len()
        );
        std::fs::write(path, json).unwrap();
    }
}

fn bounds(p: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for v in p {
        for c in 0..3 {
            lo[c] = lo[c].min(v[c]);
            hi[c] = hi[c].max(v[c]);
        }
    }
    (lo, hi)
}

/// A unit box: its corners (per face) and 12 outward triangles.
fn unit_box() -> (Vec<[f32; 3]>, Vec<u32>) {
    let (p, i) = common::boxed(glam::Vec3::ZERO, glam::Vec3::ONE, false);
    (p, i)
}

fn bake_ok(input: &Path, out: &Path, extra: &[&str]) {
    let mut args = extra.to_vec();
    if !extra.contains(&"--size") {
        args.extend(["--size", "32"]);
    }
    let o = common::bake_cpu(input, out, &args);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_node_chain_fifty_thousand_deep_loads_and_bakes() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = Doc::default();
    let (p, i) = unit_box();
    let (pa, ia) = (doc.positions(&p), doc.indices(&i));
    let mesh = doc.mesh(&format!(r#""POSITION":{pa}"#), Some(ia));
    const DEPTH: usize = 50_000;
    // Node k's child is k + 1; each moves 1e-3 along x; the last holds the box.
    for k in 0..DEPTH {
        let child = if k + 1 < DEPTH {
            format!(r#","children":[{}]"#, k + 1)
        } else {
            format!(r#","mesh":{mesh}"#)
        };
        doc.node(format!(r#""translation":[0.001,0,0]{child}"#));
    }
    doc.roots.push(0);
    let path = dir.path().join("deep.gltf");
    doc.write(&path);
    let scene = load::load(&path).unwrap();
    assert_eq!(scene.objects.len(), 1);
    // 50,000 translations of 1e-3 (summed in f32 through the matrices).
    assert!(
        (scene.bounds.min.x - 50.0).abs() < 0.05,
        "{:?}",
        scene.bounds
    );
    bake_ok(&path, &dir.path().join("out"), &[]);
}

#[test]
fn three_thousand_tiny_meshes_each_get_a_map() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = Doc::default();
    const MESHES: usize = 3000;
    for k in 0..MESHES {
        let x = (k % 60) as f32 * 2.0;
        let z = (k / 60) as f32 * 2.0;
        let p = [[x, 0.0, z], [x + 1.0, 0.0, z], [x, 0.0, z - 1.0]];
        let pa = doc.positions(&p);
        let mesh = doc.mesh(&format!(r#""POSITION":{pa}"#), None);
        let node = doc.node(format!(r#""mesh":{mesh}"#));
        doc.roots.push(node);
    }
    let path = dir.path().join("many.gltf");
    doc.write(&path);
    let out = dir.path().join("out");
    bake_ok(&path, &out, &["--size", "16", "--no-glb"]);
    let exrs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "exr")
        })
        .count();
    assert_eq!(exrs, MESHES);
}

#[test]
fn one_mesh_of_two_million_triangles_bakes_on_its_own_uvs() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = Doc::default();
    // A 1000 × 1000-quad grid on y = 0 with UVs over the unit square.
    const N: usize = 1000;
    let mut p = Vec::with_capacity((N + 1) * (N + 1));
    let mut uv: Vec<u8> = Vec::new();
    for j in 0..=N {
        for i in 0..=N {
            let (u, v) = (i as f32 / N as f32, j as f32 / N as f32);
            p.push([u, 0.0, v]);
            uv.extend(u.to_le_bytes());
            uv.extend(v.to_le_bytes());
        }
    }
    let mut idx = Vec::with_capacity(N * N * 6);
    for j in 0..N as u32 {
        for i in 0..N as u32 {
            let a = j * (N as u32 + 1) + i;
            let (b, c, d) = (a + 1, a + N as u32 + 1, a + N as u32 + 2);
            idx.extend([a, c, b, b, c, d]);
        }
    }
    let pa = doc.positions(&p);
    let uvv = doc.view(&uv, None);
    let ta = doc.accessor(format!(
        r#""bufferView":{uvv},"componentType":5126,"count":{},"type":"VEC2""#,
        p.len()
    ));
    let ia = doc.indices(&idx);
    let mesh = doc.mesh(&format!(r#""POSITION":{pa},"TEXCOORD_0":{ta}"#), Some(ia));
    let node = doc.node(format!(r#""mesh":{mesh}"#));
    doc.roots.push(node);
    let path = dir.path().join("big.gltf");
    doc.write(&path);
    let scene = load::load(&path).unwrap();
    assert_eq!(scene.objects[0].triangle_count(), 2 * N * N);
    bake_ok(
        &path,
        &dir.path().join("out"),
        &["--texcoord", "0", "--no-glb"],
    );
}

#[test]
fn sparse_accessors_substitute_their_values() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = Doc::default();
    let (p, i) = unit_box();
    // The dense base is the box squashed flat (y = 0); sparse values restore
    // the four top corners (y = 1), by u16 indices.
    let flat: Vec<[f32; 3]> = p.iter().map(|v| [v[0], 0.0, v[2]]).collect();
    let top: Vec<u16> = (0..p.len() as u16)
        .filter(|&k| p[k as usize][1] == 1.0)
        .collect();
    let bytes: Vec<u8> = flat
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let base = doc.view(&bytes, None);
    let idx_bytes: Vec<u8> = top.iter().flat_map(|k| k.to_le_bytes()).collect();
    let iv = doc.view(&idx_bytes, None);
    let val_bytes: Vec<u8> = top
        .iter()
        .flat_map(|&k| p[k as usize])
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let vv = doc.view(&val_bytes, None);
    let pa = doc.accessor(format!(
        r#""bufferView":{base},"componentType":5126,"count":{},"type":"VEC3","min":[0,0,0],"max":[1,1,1],"sparse":{{"count":{},"indices":{{"bufferView":{iv},"componentType":5123}},"values":{{"bufferView":{vv}}}}}"#,
        p.len(),
        top.len()
    ));
    let ia = doc.indices(&i);
    let mesh = doc.mesh(&format!(r#""POSITION":{pa}"#), Some(ia));
    let node = doc.node(format!(r#""mesh":{mesh}"#));
    doc.roots.push(node);
    let path = dir.path().join("sparse.gltf");
    doc.write(&path);
    let scene = load::load(&path).unwrap();
    let loaded = &scene.objects[0].primitives[0].positions;
    assert!(!top.is_empty() && top.len() < p.len());
    for (a, b) in loaded.iter().zip(&p) {
        assert_eq!(a.to_array(), *b);
    }
    bake_ok(&path, &dir.path().join("out"), &[]);
}

/// The unit box with KHR_mesh_quantization: i16 normalised positions
/// (scaled back by the node), u8 normalised texture coordinates.
fn quantized_box(path: &Path) -> (Vec<[f32; 3]>, Vec<[f32; 2]>) {
    let mut doc = Doc::default();
    doc.required.push("KHR_mesh_quantization");
    let (p, i) = unit_box();
    // Position c in [0, 1] stored as round(c · 32767) / 32767 (SNORM16), padded to 8 bytes.
    let mut bytes = Vec::new();
    for v in &p {
        for c in v {
            bytes.extend(((c * 32767.0).round() as i16).to_le_bytes());
        }
        bytes.extend([0, 0]);
    }
    let pv = doc.view(&bytes, Some(8));
    let pa = doc.accessor(format!(
        r#""bufferView":{pv},"componentType":5122,"normalized":true,"count":{},"type":"VEC3","min":[0,0,0],"max":[32767,32767,32767]"#,
        p.len()
    ));
    let uv: Vec<[f32; 2]> = p.iter().map(|v| [v[0], v[2]]).collect();
    let mut uvb = Vec::new();
    for t in &uv {
        uvb.extend([(t[0] * 255.0) as u8, (t[1] * 255.0) as u8, 0, 0]);
    }
    let tv = doc.view(&uvb, Some(4));
    let ta = doc.accessor(format!(
        r#""bufferView":{tv},"componentType":5121,"normalized":true,"count":{},"type":"VEC2""#,
        p.len()
    ));
    let ia = doc.indices(&i);
    let mesh = doc.mesh(&format!(r#""POSITION":{pa},"TEXCOORD_0":{ta}"#), Some(ia));
    let node = doc.node(format!(r#""mesh":{mesh},"scale":[2,2,2]"#));
    doc.roots.push(node);
    doc.write(path);
    (p, uv)
}

#[test]
fn khr_mesh_quantization_positions_and_uvs_are_decoded() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quantized.gltf");
    let (p, uv) = quantized_box(&path);
    let scene = load::load(&path).unwrap();
    let prim = &scene.objects[0].primitives[0];
    for (a, b) in prim.positions.iter().zip(&p) {
        // The node's scale 2, and SNORM16 rounding.
        assert!((a.to_array()[0] - 2.0 * b[0]).abs() < 1e-4, "{a} vs {b:?}");
        assert!((a.to_array()[1] - 2.0 * b[1]).abs() < 1e-4, "{a} vs {b:?}");
    }
    let loaded_uv = prim.texcoords[0].as_ref().unwrap();
    for (a, b) in loaded_uv.iter().zip(&uv) {
        assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
    }
    bake_ok(&path, &dir.path().join("out"), &[]);
}

#[test]
fn meshopt_and_draco_are_refused_by_name_and_nothing_is_written() {
    for ext in ["EXT_meshopt_compression", "KHR_draco_mesh_compression"] {
        let dir = tempfile::tempdir().unwrap();
        let mut doc = Doc::default();
        doc.required.push(ext);
        let (p, i) = unit_box();
        let (pa, ia) = (doc.positions(&p), doc.indices(&i));
        let mesh = doc.mesh(&format!(r#""POSITION":{pa}"#), Some(ia));
        let node = doc.node(format!(r#""mesh":{mesh}"#));
        doc.roots.push(node);
        let path = dir.path().join("compressed.gltf");
        doc.write(&path);
        let out = dir.path().join("out");
        let o = aobake(&["bake", path.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert!(!o.status.success());
        let err = stderr(&o);
        assert!(
            err.contains(ext) && err.contains("compressed.gltf"),
            "{err}"
        );
        assert!(!out.exists(), "a refused bake left {}", out.display());
    }
}
