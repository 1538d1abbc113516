//! Thesis-style benchmark (Carlsson 2010 §4): a fixed camera path at 1280×720
//! through several scenes, in the variants baseline AOV, baked self-occlusion
//! with stencil culling, pre-calculated volumes, and AOV at ½ and ¼ resolution.
//! Prints min / mean / max GPU frame time (timestamps; wall time where the
//! device has none), fragment-shader invocations and samples passing the
//! stencil per frame, and writes one PNG per scene and variant.
//!
//! ```text
//! cargo run --release -p aobake-runtime --example flythrough -- [--frames N]
//!     [--size WxH] [--out DIR] [--scenes DIR] [--only NAME]
//! ```
//!
//! Without `--scenes` it renders the three generated scenes (box on a plane,
//! multiple boxes, stairs) with all-open maps: the timings and fragment counts
//! of the baked variant are those of real maps (culling depends on stencil
//! ids, not on map values), but its images lack the self-occlusion. With
//! `--scenes DIR` it renders every `*.aort` file there, as written by the
//! baker-side helper `cargo run --release --example runtime_scenes -- DIR`
//! (root package; it bakes real maps and adds the indoor scenes), see
//! `runtime/README.md`. `--write-scenes DIR` writes the generated scenes as
//! `.aort` files (open maps) for that helper to bake, and exits.

use std::path::{Path, PathBuf};
use std::time::Instant;

use aobake_runtime::*;
use glam::{Mat4, Vec3};

struct Object {
    positions: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    indices: Vec<u32>,
    map: Vec<f32>,
    map_size: (u32, u32),
    instances: Vec<Mat4>,
}

struct Scene {
    name: String,
    delta: f32,
    objects: Vec<Object>,
    /// True when the maps are real bakes.
    baked: bool,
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
fn generated_scenes() -> Vec<Scene> {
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
fn read_aort(path: &Path) -> std::io::Result<Scene> {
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
fn write_aort(path: &Path, scene: &Scene) -> std::io::Result<()> {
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

struct Args {
    frames: u32,
    width: u32,
    height: u32,
    out: PathBuf,
    scenes: Option<PathBuf>,
    only: Option<String>,
    write_scenes: Option<PathBuf>,
}

fn parse_args() -> Args {
    let mut a = Args {
        frames: 8,
        width: 1280,
        height: 720,
        out: PathBuf::from("flythrough-out"),
        scenes: None,
        only: None,
        write_scenes: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut v = || it.next().unwrap_or_else(|| panic!("{k} needs a value"));
        match k.as_str() {
            "--frames" => a.frames = v().parse().expect("--frames N"),
            "--size" => {
                let s = v();
                let (w, h) = s.split_once('x').expect("--size WxH");
                (a.width, a.height) = (w.parse().unwrap(), h.parse().unwrap());
            }
            "--out" => a.out = v().into(),
            "--scenes" => a.scenes = Some(v().into()),
            "--only" => a.only = Some(v()),
            "--write-scenes" => a.write_scenes = Some(v().into()),
            other => panic!("unknown argument {other}; see the file header for usage"),
        }
    }
    a
}

fn device() -> (wgpu::Device, wgpu::Queue, String) {
    pollster::block_on(async {
        let instance = wgpu::Instance::new({
            let mut d = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            d.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
            d
        });
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                ..Default::default()
            })
            .await
            .expect("no gpu adapter");
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("flythrough::device"),
                required_features: adapter.features() & optional_features(),
                required_limits: adapter.limits(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .expect("device");
        (device, queue, format!("{} ({:?})", info.name, info.backend))
    })
}

struct Variant {
    name: &'static str,
    mode: Mode,
    source: VolumeSource,
    resolution: Resolution,
}

const VARIANTS: [Variant; 5] = [
    Variant {
        name: "baseline",
        mode: Mode::LiveReference,
        source: VolumeSource::VertexPulling,
        resolution: Resolution::Full,
    },
    Variant {
        name: "baked+stencil",
        mode: Mode::Composite,
        source: VolumeSource::VertexPulling,
        resolution: Resolution::Full,
    },
    Variant {
        name: "precomputed",
        mode: Mode::LiveReference,
        source: VolumeSource::Precomputed,
        resolution: Resolution::Full,
    },
    Variant {
        name: "upsample-1/2",
        mode: Mode::LiveReference,
        source: VolumeSource::VertexPulling,
        resolution: Resolution::Half,
    },
    Variant {
        name: "upsample-1/4",
        mode: Mode::LiveReference,
        source: VolumeSource::VertexPulling,
        resolution: Resolution::Quarter,
    },
];

fn bounds(scene: &Scene) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for o in &scene.objects {
        for m in &o.instances {
            for p in &o.positions {
                let q = m.transform_point3(Vec3::from(*p));
                lo = lo.min(q);
                hi = hi.max(q);
            }
        }
    }
    (lo, hi)
}

/// The fixed path. Outdoor scenes: a quarter orbit around the scene, slightly
/// descending. Indoor scenes (name contains "cornell", "room" or "sponza"): a
/// sideways walk along the +z side of the interior, looking at the centre.
fn camera_at(scene: &Scene, t: f32, aspect: f32) -> Camera {
    let (lo, hi) = bounds(scene);
    let (c, e) = ((lo + hi) * 0.5, hi - lo);
    let indoor = ["cornell", "room", "sponza"]
        .iter()
        .any(|k| scene.name.contains(k));
    if indoor {
        let eye = c + Vec3::new(0.35 * e.x * (t - 0.5), -0.1 * e.y, 0.42 * e.z);
        let look = c + Vec3::new(-0.2 * e.x * (t - 0.5), -0.25 * e.y, -0.1 * e.z);
        return Camera::look_at(eye, look, Vec3::Y, 1.1, aspect, 0.002 * e.length());
    }
    let r = e.length() * 0.75;
    let a = 0.6 + t * std::f32::consts::FRAC_PI_2;
    let eye = c + Vec3::new(r * a.cos(), r * (0.55 - 0.15 * t), r * a.sin());
    Camera::look_at(
        eye,
        Vec3::new(c.x, lo.y + 0.2 * e.y, c.z),
        Vec3::Y,
        0.9,
        aspect,
        0.01 * r,
    )
}

fn main() {
    let args = parse_args();
    if let Some(dir) = &args.write_scenes {
        std::fs::create_dir_all(dir).unwrap();
        for s in generated_scenes() {
            let path = dir.join(format!("{}.aort", s.name));
            write_aort(&path, &s).unwrap();
            println!("wrote {}", path.display());
        }
        return;
    }
    let (device, queue, adapter) = device();
    let mut scenes = match &args.scenes {
        Some(dir) => {
            let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
                .expect("--scenes DIR")
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "aort"))
                .collect();
            files.sort();
            files
                .iter()
                .map(|p| read_aort(p).expect("read scene"))
                .collect()
        }
        None => generated_scenes(),
    };
    if let Some(only) = &args.only {
        scenes.retain(|s| s.name.contains(only.as_str()));
    }
    std::fs::create_dir_all(&args.out).unwrap();
    println!(
        "adapter: {adapter}; {}x{}, {} frames per variant",
        args.width, args.height, args.frames
    );
    println!("| scene | tris | variant | min ms | mean ms | max ms | ratio (mean) | frag. invocations | samples passed | wall ms |");
    println!("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    let (w, h) = (args.width, args.height);
    let make = |label, format| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    };
    let ao = make("flythrough::ao", AO_FORMAT);
    let color = make("flythrough::color", wgpu::TextureFormat::Rgba8Unorm);
    let (aov, cv) = (
        ao.create_view(&Default::default()),
        color.create_view(&Default::default()),
    );
    for scene in &scenes {
        let tris: usize = scene
            .objects
            .iter()
            .map(|o| o.indices.len() / 3 * o.instances.len())
            .sum();
        let mut baseline_mean = None;
        for v in &VARIANTS {
            let opts = RuntimeOptions {
                max_distance: scene.delta,
                mode: v.mode,
                volume_source: v.source,
                resolution: v.resolution,
                collect_stats: true,
                ..Default::default()
            };
            let mut rt = Runtime::new(&device, &queue, &opts).unwrap();
            for o in &scene.objects {
                let mesh = rt
                    .add_mesh(
                        &device,
                        &MeshData {
                            positions: &o.positions,
                            normals: &[],
                            uvs: &o.uvs,
                            indices: &o.indices,
                        },
                    )
                    .unwrap();
                let map = rt
                    .add_map(
                        &device,
                        &queue,
                        &MapData {
                            texels: &o.map,
                            width: o.map_size.0,
                            height: o.map_size.1,
                            max_distance: None,
                        },
                    )
                    .unwrap();
                for &m in &o.instances {
                    rt.add_instance(Instance {
                        mesh,
                        transform: m,
                        map: Some(map),
                    });
                }
            }
            let (mut times, mut walls, mut frags, mut passed) =
                (Vec::new(), Vec::new(), 0u64, 0u64);
            // One warm-up frame (pipeline compilation, volume upload), then the path.
            for f in 0..=args.frames {
                let t = if args.frames > 1 {
                    (f.max(1) - 1) as f32 / (args.frames - 1) as f32
                } else {
                    0.0
                };
                let camera = camera_at(scene, t, w as f32 / h as f32);
                let start = Instant::now();
                let mut encoder = device.create_command_encoder(&Default::default());
                rt.render(
                    &device,
                    &queue,
                    &mut encoder,
                    &camera,
                    &Targets {
                        ao: &aov,
                        color: &cv,
                        width: w,
                        height: h,
                    },
                )
                .unwrap();
                queue.submit([encoder.finish()]);
                let stats = rt.read_stats(&device, &queue).unwrap();
                let wall = start.elapsed().as_secs_f64() * 1e3;
                if f == 0 {
                    continue;
                }
                walls.push(wall);
                times.push(stats.gpu_time_ms.unwrap_or(wall));
                frags += stats.volume_fragments.unwrap_or(0);
                passed += stats.volume_samples_passed;
                if f == 1 {
                    let px = readback::read_texture_bytes(&device, &queue, &color, 4).unwrap();
                    let img = image::RgbaImage::from_raw(w, h, px).unwrap();
                    img.save(args.out.join(format!(
                        "{}-{}.png",
                        scene.name,
                        v.name.replace('/', "_")
                    )))
                    .unwrap();
                }
            }
            let n = times.len() as f64;
            let mean = times.iter().sum::<f64>() / n;
            let min = times.iter().copied().fold(f64::MAX, f64::min);
            let max = times.iter().copied().fold(0.0, f64::max);
            let base = *baseline_mean.get_or_insert(mean);
            println!(
                "| {}{} | {tris} | {} | {min:.1} | {mean:.1} | {max:.1} | {:.2} | {:.0} | {:.0} | {:.1} |",
                scene.name,
                if scene.baked { "" } else { " (open maps)" },
                v.name,
                mean / base,
                frags as f64 / n,
                passed as f64 / n,
                walls.iter().sum::<f64>() / n
            );
        }
    }
}
