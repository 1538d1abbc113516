//! Shared test helpers: generated glTF scenes with known answers, the test GPU,
//! and per-texel access to a bake.
#![allow(dead_code, unreachable_pub, missing_docs)]

use std::path::Path;
use std::sync::OnceLock;

use aobake::gpu::{AdapterPreference, GpuContext, OcclusionPass, RasterPass};
use aobake::pipeline::ObjectInputs;
use aobake::stages::evaluate::analytic_sums;
use aobake::stages::evaluate::TexelGBuffer;
use aobake::stages::gbuffer::{self, TexelBuffer, UvTriangle};
use aobake::stages::plan::CullPlan;
use aobake::{BakeConfig, Evaluator, MapSize};
use aobake_shaders::Falloff;
use glam::Vec3;

/// One mesh of a generated scene: positions, triangle indices, one node at identity.
pub struct MeshSpec {
    pub name: &'static str,
    pub positions: Vec<[f32; 3]>,
    pub indices: Vec<u32>,
}

/// Writes a minimal valid GLB with one node per mesh.
pub fn write_glb(path: &Path, meshes: &[MeshSpec]) {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut json_meshes = Vec::new();
    let mut nodes = Vec::new();
    for (k, m) in meshes.iter().enumerate() {
        let pos_off = bin.len();
        for p in &m.positions {
            for c in p {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
        let pos_len = bin.len() - pos_off;
        let idx_off = bin.len();
        for i in &m.indices {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        let idx_len = bin.len() - idx_off;
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for p in &m.positions {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let v0 = views.len();
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{pos_off},"byteLength":{pos_len},"target":34962}}"#
        ));
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{idx_off},"byteLength":{idx_len},"target":34963}}"#
        ));
        let a0 = accessors.len();
        accessors.push(format!(
            r#"{{"bufferView":{v0},"componentType":5126,"count":{},"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]}}"#,
            m.positions.len(), lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
        ));
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5125,"count":{},"type":"SCALAR"}}"#,
            v0 + 1,
            m.indices.len()
        ));
        json_meshes.push(format!(
            r#"{{"name":"{}","primitives":[{{"attributes":{{"POSITION":{a0}}},"indices":{}}}]}}"#,
            m.name,
            a0 + 1
        ));
        nodes.push(format!(r#"{{"mesh":{k},"name":"{}"}}"#, m.name));
    }
    let node_ids: Vec<String> = (0..meshes.len()).map(|i| i.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0","generator":"aobake tests"}},"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],"meshes":[{}],"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{}}}]}}"#,
        node_ids.join(","),
        nodes.join(","),
        json_meshes.join(","),
        accessors.join(","),
        views.join(","),
        bin.len()
    );
    let mut json = json.into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    // Atomically: tests running in parallel may write and read one scene file.
    let tmp = path.with_extension(format!("{}.tmp", std::process::id()));
    let tmp = tmp.with_file_name(format!(
        "{}.{:?}",
        tmp.file_name().unwrap().to_string_lossy(),
        std::thread::current().id()
    ));
    std::fs::write(&tmp, out).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

/// Writes `scene.gltf` + `scene.bin`: mesh 0 "Floor" (a 1×1 quad facing +y)
/// at node 0 (x = 0, under mesh 1 "Roof", a 2×2 quad 0.25 above it facing
/// down, node 1) and at node 2 (x = 6, in the open).
pub fn write_instanced_scene(dir: &Path) -> std::path::PathBuf {
    let v = Vec3::new;
    let (mut floor, mut fi) = (Vec::new(), Vec::new());
    quad(
        &mut floor,
        &mut fi,
        v(-0.5, 0.0, -0.5),
        v(-0.5, 0.0, 0.5),
        v(0.5, 0.0, 0.5),
        v(0.5, 0.0, -0.5),
    );
    let (mut roof, mut ri) = (Vec::new(), Vec::new());
    quad(
        &mut roof,
        &mut ri,
        v(-1.0, 0.25, -1.0),
        v(1.0, 0.25, -1.0),
        v(1.0, 0.25, 1.0),
        v(-1.0, 0.25, 1.0),
    );
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    for (positions, indices) in [(&floor, &fi), (&roof, &ri)] {
        let (off, len) = (bin.len(), positions.len() * 12);
        bin.extend(
            positions
                .iter()
                .flatten()
                .flat_map(|c: &f32| c.to_le_bytes()),
        );
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{off},"byteLength":{len},"target":34962}}"#
        ));
        let (lo, hi) = positions
            .iter()
            .fold(([f32::MAX; 3], [f32::MIN; 3]), |(l, h), p| {
                (
                    [l[0].min(p[0]), l[1].min(p[1]), l[2].min(p[2])],
                    [h[0].max(p[0]), h[1].max(p[1]), h[2].max(p[2])],
                )
            });
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5126,"count":{},"type":"VEC3","min":{lo:?},"max":{hi:?}}}"#,
            views.len() - 1,
            positions.len()
        ));
        let (off, len) = (bin.len(), indices.len() * 4);
        bin.extend(indices.iter().flat_map(|i: &u32| i.to_le_bytes()));
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{off},"byteLength":{len},"target":34963}}"#
        ));
        accessors.push(format!(
            r#"{{"bufferView":{},"componentType":5125,"count":{},"type":"SCALAR"}}"#,
            views.len() - 1,
            indices.len()
        ));
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0","generator":"aobake tests"}},"scene":0,"scenes":[{{"nodes":[0,1,2]}}],
"nodes":[{{"mesh":0,"name":"covered"}},{{"mesh":1,"name":"roof"}},{{"mesh":0,"name":"open","translation":[6,0,0]}}],
"materials":[{{"name":"floor"}}],
"meshes":[{{"name":"Floor","primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"material":0}}]}},{{"name":"Roof","primitives":[{{"attributes":{{"POSITION":2}},"indices":3}}]}}],
"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{},"uri":"scene.bin"}}]}}"#,
        accessors.join(","),
        views.join(","),
        bin.len()
    );
    std::fs::write(dir.join("scene.bin"), bin).unwrap();
    let path = dir.join("scene.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

/// A quad (two triangles) with corners a, b, c, d in order; front side = (b-a)×(d-a).
pub fn quad(
    positions: &mut Vec<[f32; 3]>,
    indices: &mut Vec<u32>,
    a: Vec3,
    b: Vec3,
    c: Vec3,
    d: Vec3,
) {
    let base = positions.len() as u32;
    positions.extend([a, b, c, d].map(|v| v.to_array()));
    indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
}

/// An axis-aligned box with outward (or inward) facing quads, as its own mesh data.
pub fn boxed(lo: Vec3, hi: Vec3, inward: bool) -> (Vec<[f32; 3]>, Vec<u32>) {
    let (mut p, mut i) = (Vec::new(), Vec::new());
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let (a, b) = (lo, hi);
    let faces = [
        [
            c(a.x, a.y, a.z),
            c(a.x, b.y, a.z),
            c(b.x, b.y, a.z),
            c(b.x, a.y, a.z),
        ], // bottom, -z
        [
            c(a.x, a.y, b.z),
            c(b.x, a.y, b.z),
            c(b.x, b.y, b.z),
            c(a.x, b.y, b.z),
        ], // top, +z
        [
            c(a.x, a.y, a.z),
            c(b.x, a.y, a.z),
            c(b.x, a.y, b.z),
            c(a.x, a.y, b.z),
        ], // -y
        [
            c(a.x, b.y, a.z),
            c(a.x, b.y, b.z),
            c(b.x, b.y, b.z),
            c(b.x, b.y, a.z),
        ], // +y
        [
            c(a.x, a.y, a.z),
            c(a.x, a.y, b.z),
            c(a.x, b.y, b.z),
            c(a.x, b.y, a.z),
        ], // -x
        [
            c(b.x, a.y, a.z),
            c(b.x, b.y, a.z),
            c(b.x, b.y, b.z),
            c(b.x, a.y, b.z),
        ], // +x
    ];
    for f in faces {
        if inward {
            quad(&mut p, &mut i, f[0], f[3], f[2], f[1]);
        } else {
            quad(&mut p, &mut i, f[0], f[1], f[2], f[3]);
        }
    }
    (p, i)
}

/// The GPU context used by tests: the CPU adapter (lavapipe) first, one per process.
pub fn test_gpu() -> &'static Evaluator {
    static GPU: OnceLock<Evaluator> = OnceLock::new();
    GPU.get_or_init(|| {
        let ctx = GpuContext::new(AdapterPreference::CpuFirst).unwrap_or_else(|e| {
            panic!("{e}\nGPU tests need a Vulkan driver: apt-get install mesa-vulkan-drivers (or set AOBAKE_SKIP_GPU_TESTS=1 to report them as ignored)")
        });
        eprintln!("test gpu: {}", ctx.describe());
        let raster = RasterPass::new(&ctx.device);
        let occlusion = OcclusionPass::new(&ctx.device);
        Evaluator::Gpu {
            ctx,
            raster,
            occlusion,
            on_failure: aobake::stages::evaluate::OnGpuFailure::Fail,
        }
    })
}

/// A file under `../shared/assets`.
pub fn shared(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets")
        .join(rel)
}

/// One object's stage inputs and its plan, as `bake()` prepares them.
pub struct Prepared {
    pub inputs: ObjectInputs,
    pub plan: CullPlan,
}

impl std::ops::Deref for Prepared {
    type Target = ObjectInputs;
    fn deref(&self) -> &ObjectInputs {
        &self.inputs
    }
}

/// Loads `path` and prepares every object's bake inputs and plan as `bake()` would.
pub fn scene_inputs(path: &Path, config: &BakeConfig) -> Vec<(String, Prepared)> {
    let scene = aobake::stages::load::load(path).unwrap();
    let prepared = aobake::pipeline::SceneBake::new(&scene, config, &Evaluator::Cpu).unwrap();
    scene
        .objects
        .iter()
        .map(|o| {
            let inputs = prepared.inputs(o).unwrap();
            let plan = inputs.plan(config);
            (o.name.clone(), Prepared { inputs, plan })
        })
        .collect()
}

/// The analytic result of one object before padding: raw sums and the seed's
/// accessibility 1 − sat(sum).
pub struct ObjectBake {
    pub accessibility: Vec<f32>,
    pub sum: Vec<f32>,
    pub max: Vec<f32>,
    pub covered: Vec<bool>,
    pub size: u32,
}

impl ObjectBake {
    fn from_sums(sums: aobake::gpu::TexelSums, size: u32) -> Self {
        ObjectBake {
            accessibility: sums.sum.iter().map(|&s| 1.0 - s.clamp(0.0, 1.0)).collect(),
            covered: sums.sum.iter().map(|&s| s >= 0.0).collect(),
            sum: sums.sum,
            max: sums.max,
            size,
        }
    }
}

/// The analytic method's falloff in `config` (the default for a ray-traced config).
pub fn falloff(config: &BakeConfig) -> Falloff {
    match &config.occlusion {
        aobake::Occlusion::Analytic(a) => a.falloff,
        aobake::Occlusion::Raytrace(_) => Falloff::default(),
    }
}

/// The analytic sums of `prepared` on `evaluator`, with its own G-buffer pass.
pub fn evaluate(evaluator: &Evaluator, config: &BakeConfig, prepared: &Prepared) -> ObjectBake {
    let gbuffer = config
        .occlusion
        .gbuffer(evaluator, config.size, &prepared.receivers);
    let sums = analytic_sums(
        evaluator,
        &gbuffer,
        &prepared.eval_inputs(&prepared.plan),
        falloff(config),
        &mut |_| {},
        &|_, _| {},
    )
    .unwrap();
    ObjectBake::from_sums(sums, config.size.get())
}

/// The accessibility map of `prepared` by the whole evaluate stage of
/// `config`'s method (the union's rays included), before padding.
pub fn evaluate_map(
    evaluator: &Evaluator,
    config: &BakeConfig,
    prepared: &Prepared,
) -> aobake::AoMap {
    let gbuffer = config
        .occlusion
        .gbuffer(evaluator, config.size, &prepared.receivers);
    config
        .occlusion
        .evaluate(
            evaluator,
            &gbuffer,
            &prepared.eval_inputs(&prepared.plan),
            &mut |_| {},
            &|_, _| {},
        )
        .unwrap()
        .map
}

/// The analytic sums over a given CPU texel G-buffer (both backends then see
/// identical receivers: the GPU-vs-CPU test of the occlusion pass alone).
pub fn evaluate_texels(
    evaluator: &Evaluator,
    texels: &TexelBuffer,
    prepared: &Prepared,
    falloff: Falloff,
) -> ObjectBake {
    let gbuffer = TexelGBuffer::try_from(texels.clone()).unwrap();
    let sums = analytic_sums(
        evaluator,
        &gbuffer,
        &prepared.eval_inputs(&prepared.plan),
        falloff,
        &mut |_| {},
        &|_, _| {},
    )
    .unwrap();
    ObjectBake::from_sums(sums, texels.width as u32)
}

/// CPU texel G-buffer of a bake's receivers (for texel world positions in tests).
pub fn texel_positions(size: MapSize, receivers: &[UvTriangle]) -> TexelBuffer {
    gbuffer::rasterize_map(size, receivers)
}

/// A map size for tests.
pub fn map_size(edge: u32) -> MapSize {
    MapSize::new(edge).unwrap()
}

/// Texels whose 3×3 neighbourhood is covered in both the bake and the CPU G-buffer
/// ("away from chart edges").
pub fn interior_texels(bake: &ObjectBake, gbuf: &TexelBuffer) -> Vec<usize> {
    let n = bake.size as usize;
    let mut out = Vec::new();
    for j in 1..n - 1 {
        for i in 1..n - 1 {
            let ok = (-1i64..=1).all(|dj| {
                (-1i64..=1).all(|di| {
                    let k = ((j as i64 + dj) as usize) * n + (i as i64 + di) as usize;
                    bake.covered[k] && gbuf.covered[k]
                })
            });
            if ok {
                out.push(j * n + i);
            }
        }
    }
    out
}

/// Runs the `aobake` binary with `args` (RUST_LOG=warn) and waits for it.
pub fn aobake(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run aobake")
}

/// `aobake bake INPUT -o OUT --backend cpu EXTRA...`.
pub fn bake_cpu(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "bake",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ];
    args.extend_from_slice(extra);
    aobake(&args)
}

/// A finished command's stderr as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// One mesh of a generated .gltf with bake UVs: positions, TEXCOORD_0, triangles.
pub struct UvMeshSpec {
    pub name: &'static str,
    pub positions: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    pub indices: Vec<u32>,
}

/// Writes a .gltf (buffer as a data URI) with one node per mesh, at identity,
/// each mesh with POSITION, TEXCOORD_0 and indices.
pub fn write_gltf_with_uvs(path: &Path, meshes: &[UvMeshSpec]) {
    use base64::Engine;
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut json_meshes) = (Vec::new(), Vec::new(), Vec::new());
    let mut view = |bin: &mut Vec<u8>, bytes: Vec<u8>| {
        let at = bin.len();
        bin.extend(bytes);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(format!(
            r#"{{"buffer":0,"byteOffset":{at},"byteLength":{}}}"#,
            bin.len() - at
        ));
        views.len() - 1
    };
    for m in meshes {
        let le = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let pv = view(&mut bin, le(&m.positions.concat()));
        let uv = view(&mut bin, le(&m.uvs.concat()));
        let iv = view(
            &mut bin,
            m.indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
        );
        let bound = |f: fn(f32, f32) -> f32, start: f32| {
            (0..3)
                .map(|c| m.positions.iter().map(|q| q[c]).fold(start, f).to_string())
                .collect::<Vec<_>>()
                .join(",")
        };
        let a = accessors.len();
        accessors.push(format!(
            r#"{{"bufferView":{pv},"componentType":5126,"count":{},"type":"VEC3","min":[{}],"max":[{}]}}"#,
            m.positions.len(),
            bound(f32::min, f32::MAX),
            bound(f32::max, f32::MIN)
        ));
        accessors.push(format!(
            r#"{{"bufferView":{uv},"componentType":5126,"count":{},"type":"VEC2"}}"#,
            m.uvs.len()
        ));
        accessors.push(format!(
            r#"{{"bufferView":{iv},"componentType":5125,"count":{},"type":"SCALAR"}}"#,
            m.indices.len()
        ));
        json_meshes.push(format!(
            r#"{{"name":"{}","primitives":[{{"attributes":{{"POSITION":{a},"TEXCOORD_0":{}}},"indices":{}}}]}}"#,
            m.name,
            a + 1,
            a + 2
        ));
    }
    let nodes: Vec<String> = (0..meshes.len())
        .map(|k| format!(r#"{{"mesh":{k}}}"#))
        .collect();
    let ids: Vec<String> = (0..meshes.len()).map(|k| k.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],"meshes":[{}],"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}]}}"#,
        ids.join(","),
        nodes.join(","),
        json_meshes.join(","),
        accessors.join(","),
        views.join(","),
        bin.len(),
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    std::fs::write(path, json).unwrap();
}

/// Reads a single-channel map EXR written by aobake (row-major, row 0 = top).
pub fn read_map_exr(path: &Path) -> Vec<f32> {
    aobake::io::exr_read::read_exr(path).unwrap().0
}
