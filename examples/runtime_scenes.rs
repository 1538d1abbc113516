//! Bakes scenes for the runtime benchmark (`runtime/examples/flythrough/`):
//! every `.aort` file in DIR (geometry written by `flythrough --write-scenes`)
//! gets bake UVs and a self-occlusion map in place, and every glTF given is
//! loaded, baked and written as `DIR/<stem>.aort`. The runtime crate does not
//! depend on the baker, so this lives in the baker's package.
//!
//! ```text
//! cargo run --release --example runtime_scenes -- DIR [--size N] [--max-distance D] [FILE.glb ...]
//! ```
//! The map size defaults to 1024 and δ to the value stored in each `.aort`
//! (0.5 for the generated scenes) or 1.0 for glTF inputs.

use std::path::{Path, PathBuf};

use aobake::scene::{Aabb, LoadWarnings, Object, Primitive, Scene};
use aobake::BakeConfig;
use aobake::{AnalyticOptions, Backend, Evaluator, MapSize, MaxDistance, Occlusion};
use glam::{Mat4, Vec3};

struct Aort {
    delta: f32,
    objects: Vec<AortObject>,
}

struct AortObject {
    positions: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    indices: Vec<u32>,
    map: Vec<f32>,
    map_size: u32,
    instances: Vec<Mat4>,
}

fn read_aort(path: &Path) -> Aort {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"AORT1\0\0\0", "{}", path.display());
    let words: Vec<u32> = bytes[8..]
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let mut at = 0usize;
    let mut take = |n: usize| {
        let s = words[at..at + n].to_vec();
        at += n;
        s
    };
    let head = take(2);
    let mut objects = Vec::new();
    for _ in 0..head[1] {
        let h = take(5);
        let (nv, ni, mw, mh, nins) = (h[0] as usize, h[1] as usize, h[2], h[3], h[4] as usize);
        let f = |v: Vec<u32>| -> Vec<f32> { v.into_iter().map(f32::from_bits).collect() };
        let pos = f(take(3 * nv));
        let uv = f(take(2 * nv));
        let indices = take(ni);
        let map = f(take((mw * mh) as usize));
        let ins = f(take(16 * nins));
        objects.push(AortObject {
            positions: pos.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            uvs: uv.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
            indices,
            map,
            map_size: mw,
            instances: ins.chunks_exact(16).map(Mat4::from_cols_slice).collect(),
        });
    }
    Aort {
        delta: f32::from_bits(head[0]),
        objects,
    }
}

fn write_aort(path: &Path, a: &Aort) {
    let mut b: Vec<u8> = b"AORT1\0\0\0".to_vec();
    let mut put = |v: u32| b.extend_from_slice(&v.to_le_bytes());
    put(a.delta.to_bits());
    put(a.objects.len() as u32);
    for o in &a.objects {
        for v in [
            o.positions.len(),
            o.indices.len(),
            o.map_size as usize,
            o.map_size as usize,
            o.instances.len(),
        ] {
            put(v as u32);
        }
        o.positions.iter().flatten().for_each(|v| put(v.to_bits()));
        o.uvs.iter().flatten().for_each(|v| put(v.to_bits()));
        o.indices.iter().for_each(|&v| put(v));
        o.map.iter().for_each(|v| put(v.to_bits()));
        o.instances
            .iter()
            .flat_map(|m| m.to_cols_array())
            .for_each(|v| put(v.to_bits()));
    }
    std::fs::write(path, b).unwrap();
}

/// Bakes every object of `scene` (self-occlusion, CPU backend) into `.aort` objects.
fn bake_scene(scene: &Scene, size: u32, delta: f32) -> Aort {
    let config = BakeConfig {
        input: scene.path.clone(),
        size: MapSize::new(size).expect("map size"),
        max_distance: MaxDistance::World(delta),
        occlusion: Occlusion::Analytic(AnalyticOptions {
            backend: Backend::Cpu,
            ..Default::default()
        }),
        ..Default::default()
    };
    let evaluator = Evaluator::Cpu;
    let mut objects = Vec::new();
    for o in &scene.objects {
        let t = std::time::Instant::now();
        let baked = aobake::pipeline::SceneBake::new(scene, &config, &evaluator)
            .unwrap()
            .bake_object(o, &mut |_, _| {}, &|_| {})
            .unwrap();
        let (inputs, map) = (baked.inputs, baked.map.texels);
        let (mut positions, mut uvs, mut indices) = (Vec::new(), Vec::new(), Vec::new());
        for p in &inputs.uvs.primitives {
            let base = positions.len() as u32;
            positions.extend(p.positions.iter().map(|v| v.to_array()));
            uvs.extend(p.uvs.iter().copied());
            indices.extend(p.triangles.iter().flatten().map(|i| i + base));
        }
        let first_inv = o.instances[0].inverse();
        eprintln!(
            "  {}: {} triangles, {:.1} s",
            o.name,
            indices.len() / 3,
            t.elapsed().as_secs_f64()
        );
        objects.push(AortObject {
            positions,
            uvs,
            indices,
            map,
            map_size: size,
            instances: o.instances.iter().map(|m| *m * first_inv).collect(),
        });
    }
    Aort { delta, objects }
}

fn scene_of(path: &Path, a: &Aort) -> Scene {
    let mut bounds = Aabb::EMPTY;
    let objects = a
        .objects
        .iter()
        .enumerate()
        .map(|(k, o)| {
            let positions: Vec<Vec3> = o.positions.iter().map(|p| Vec3::from(*p)).collect();
            positions.iter().for_each(|&p| bounds.extend(p));
            Object {
                name: format!("object{k}"),
                mesh_index: k,
                instances: o.instances.clone(),
                nodes: (0..o.instances.len()).collect(),
                primitives: vec![Primitive {
                    index: 0,
                    positions,
                    normals: None,
                    tangents: None,
                    texcoords: Vec::new(),
                    triangles: o
                        .indices
                        .chunks_exact(3)
                        .map(|t| [t[0], t[1], t[2]])
                        .collect(),
                }],
            }
        })
        .collect();
    Scene {
        path: path.to_path_buf(),
        objects,
        bounds,
        warnings: LoadWarnings::default(),
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .expect("usage: runtime_scenes DIR [--size N] [--max-distance D] [FILE.glb ...]"),
    );
    let (mut size, mut delta, mut inputs) = (1024u32, None, Vec::new());
    while let Some(a) = args.next() {
        match a.as_str() {
            "--size" => size = args.next().unwrap().parse().unwrap(),
            "--max-distance" => delta = Some(args.next().unwrap().parse::<f32>().unwrap()),
            _ => inputs.push(PathBuf::from(a)),
        }
    }
    std::fs::create_dir_all(&dir).unwrap();
    let mut existing: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "aort"))
        .collect();
    existing.sort();
    for path in existing {
        let a = read_aort(&path);
        let d = delta.unwrap_or(a.delta);
        eprintln!(
            "{}: baking {} objects at {size}², δ = {d}",
            path.display(),
            a.objects.len()
        );
        let baked = bake_scene(&scene_of(&path, &a), size, d);
        write_aort(&path, &baked);
    }
    for input in inputs {
        let scene = aobake::stages::load::load(&input).unwrap();
        let d = delta.unwrap_or(1.0);
        eprintln!(
            "{}: baking {} objects at {size}², δ = {d}",
            input.display(),
            scene.objects.len()
        );
        let baked = bake_scene(&scene, size, d);
        let stem = input.file_stem().unwrap().to_string_lossy().into_owned();
        write_aort(&dir.join(format!("{stem}.aort")), &baked);
    }
}
