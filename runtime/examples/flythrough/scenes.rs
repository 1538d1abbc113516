//! The benchmark scenes: generated ones (box on a plane, multiple boxes,
//! stairs) and the `.aort` scene files written by the baker-side helper.

use std::path::Path;

use glam::{Mat4, Vec3};

pub(crate) struct Object {
    pub(crate) positions: Vec<[f32; 3]>,
    pub(crate) uvs: Vec<[f32; 2]>,
    pub(crate) indices: Vec<u32>,
    pub(crate) map: Vec<f32>,
    pub(crate) map_size: (u32, u32),
    pub(crate) instances: Vec<Mat4>,
}

pub(crate) struct Scene {
    pub(crate) name: String,
    pub(crate) delta: f32,
    pub(crate) objects: Vec<Object>,
    /// True when the maps are real bakes.
    pub(crate) baked: bool,
}

fn quad(p: &mut Vec<[f32; 3]>, i: &mut Vec<u32>, q: [Vec3; 4]) {
    let b = p.len() as u32;
    p.extend(q.map(|v| v.to_array()));
    i.extend([b, b + 1, b + 2, b, b + 2, b + 3]);
}

fn boxed(p: &mut Vec<[f32; 3]>, i: &mut Vec<u32>, a: Vec3, b: Vec3) {
    let v = Vec3::new;
    quad(
        p,
        i,
        [
            v(a.x, a.y, a.z),
            v(a.x, b.y, a.z),
            v(b.x, b.y, a.z),
            v(b.x, a.y, a.z),
        ],
    );
    quad(
        p,
        i,
        [
            v(a.x, a.y, b.z),
            v(b.x, a.y, b.z),
            v(b.x, b.y, b.z),
            v(a.x, b.y, b.z),
        ],
    );
    quad(
        p,
        i,
        [
            v(a.x, a.y, a.z),
            v(b.x, a.y, a.z),
            v(b.x, a.y, b.z),
            v(a.x, a.y, b.z),
        ],
    );
    quad(
        p,
        i,
        [
            v(a.x, b.y, a.z),
            v(a.x, b.y, b.z),
            v(b.x, b.y, b.z),
            v(b.x, b.y, a.z),
        ],
    );
    quad(
        p,
        i,
        [
            v(a.x, a.y, a.z),
            v(a.x, a.y, b.z),
            v(a.x, b.y, b.z),
            v(a.x, b.y, a.z),
        ],
    );
    quad(
        p,
        i,
        [
            v(b.x, a.y, a.z),
            v(b.x, b.y, a.z),
            v(b.x, b.y, b.z),
            v(b.x, a.y, b.z),
        ],
    );
}

fn object(positions: Vec<[f32; 3]>, indices: Vec<u32>) -> Object {
    Object {
        uvs: vec![[0.5, 0.5]; positions.len()],
        positions,
        indices,
        map: vec![1.0],
        map_size: (1, 1),
        instances: vec![Mat4::IDENTITY],
    }
}

fn plane(r: f32) -> Object {
    let (mut p, mut i) = (Vec::new(), Vec::new());
    let v = Vec3::new;
    quad(
        &mut p,
        &mut i,
        [v(-r, 0.0, -r), v(-r, 0.0, r), v(r, 0.0, r), v(r, 0.0, -r)],
    );
    object(p, i)
}

/// Box on a plane (14 triangles), multiple boxes (278), stairs (118).
pub(crate) fn generated_scenes() -> Vec<Scene> {
    let single = {
        let (mut p, mut i) = (Vec::new(), Vec::new());
        boxed(
            &mut p,
            &mut i,
            Vec3::new(-0.5, 0.0, -0.5),
            Vec3::new(0.5, 1.0, 0.5),
        );
        vec![plane(3.0), object(p, i)]
    };
    let multiple = {
        let mut objects = vec![plane(4.0)];
        for k in 0..23 {
            let (mut p, mut i) = (Vec::new(), Vec::new());
            let (x, z) = ((k % 5) as f32 * 1.1 - 2.2, (k / 5) as f32 * 1.1 - 2.2);
            let s = 0.25 + 0.1 * ((k * 7) % 4) as f32;
            let h = 0.3 + 0.25 * ((k * 5) % 5) as f32;
            boxed(
                &mut p,
                &mut i,
                Vec3::new(x - s, 0.0, z - s),
                Vec3::new(x + s, h, z + s),
            );
            objects.push(object(p, i));
        }
        objects
    };
    let stairs = {
        let (n, d, h, w) = (14, 0.3f32, 0.18f32, 1.2f32);
        let (mut p, mut i) = (Vec::new(), Vec::new());
        let v = Vec3::new;
        let (z0, z1) = (-w / 2.0, w / 2.0);
        for k in 0..n {
            let (x0, x1, y0, y1) = (
                k as f32 * d,
                (k + 1) as f32 * d,
                k as f32 * h,
                (k + 1) as f32 * h,
            );
            quad(
                &mut p,
                &mut i,
                [v(x0, y1, z0), v(x0, y1, z1), v(x1, y1, z1), v(x1, y1, z0)],
            );
            quad(
                &mut p,
                &mut i,
                [v(x0, y0, z0), v(x0, y0, z1), v(x0, y1, z1), v(x0, y1, z0)],
            );
            quad(
                &mut p,
                &mut i,
                [v(x0, 0.0, z1), v(x1, 0.0, z1), v(x1, y1, z1), v(x0, y1, z1)],
            );
            quad(
                &mut p,
                &mut i,
                [v(x0, 0.0, z0), v(x0, y1, z0), v(x1, y1, z0), v(x1, 0.0, z0)],
            );
        }
        let (xe, ye) = (n as f32 * d, n as f32 * h);
        quad(
            &mut p,
            &mut i,
            [v(xe, 0.0, z0), v(xe, ye, z0), v(xe, ye, z1), v(xe, 0.0, z1)],
        );
        let mut ground = plane(4.0);
        for q in &mut ground.positions {
            q[0] += 2.0;
        }
        vec![object(p, i), ground]
    };
    [
        ("box-on-plane", single),
        ("multiple-boxes", multiple),
        ("stairs", stairs),
    ]
    .into_iter()
    .map(|(name, objects)| Scene {
        name: name.into(),
        delta: 0.5,
        objects,
        baked: false,
    })
    .collect()
}

/// Reads one `.aort` file (see `examples/runtime_scenes.rs` in the root package).
pub(crate) fn read_aort(path: &Path) -> std::io::Result<Scene> {
    let bytes = std::fs::read(path)?;
    let bad = || {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not an aort file: {}", path.display()),
        )
    };
    if bytes.len() < 16 || &bytes[..8] != b"AORT1\0\0\0" {
        return Err(bad());
    }
    let mut at = 8usize;
    let mut u32s = |n: usize| -> std::io::Result<Vec<u32>> {
        let end = at + 4 * n;
        let s = bytes.get(at..end).ok_or_else(bad)?;
        at = end;
        Ok(s.chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    };
    let f = |v: Vec<u32>| -> Vec<f32> { v.into_iter().map(f32::from_bits).collect() };
    let head = u32s(2)?;
    let (delta, count) = (f32::from_bits(head[0]), head[1] as usize);
    let mut objects = Vec::with_capacity(count);
    for _ in 0..count {
        let h = u32s(5)?;
        let (nv, ni, mw, mh, nins) = (h[0] as usize, h[1] as usize, h[2], h[3], h[4] as usize);
        let pos = f(u32s(3 * nv)?);
        let uv = f(u32s(2 * nv)?);
        let indices = u32s(ni)?;
        let map = f(u32s((mw * mh) as usize)?);
        let ins = f(u32s(16 * nins)?);
        objects.push(Object {
            positions: pos.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            uvs: uv.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
            indices,
            map,
            map_size: (mw, mh),
            instances: ins.chunks_exact(16).map(Mat4::from_cols_slice).collect(),
        });
    }
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene")
        .to_owned();
    Ok(Scene {
        name,
        delta,
        objects,
        baked: true,
    })
}

/// Writes a scene as `.aort` (little-endian): magic `AORT1\0\0\0`, f32 δ,
/// u32 object count; per object u32 vertex count, index count, map width,
/// map height, instance count; then positions (3 f32 each), uvs (2 f32),
/// indices (u32), map texels (f32, row 0 = top), instances (16 f32, columns).
pub(crate) fn write_aort(path: &Path, scene: &Scene) -> std::io::Result<()> {
    let mut b: Vec<u8> = b"AORT1\0\0\0".to_vec();
    let mut put = |v: u32| b.extend_from_slice(&v.to_le_bytes());
    put(scene.delta.to_bits());
    put(scene.objects.len() as u32);
    for o in &scene.objects {
        for v in [
            o.positions.len(),
            o.indices.len(),
            o.map_size.0 as usize,
            o.map_size.1 as usize,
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
    std::fs::write(path, b)
}
