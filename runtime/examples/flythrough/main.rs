//! Thesis-style benchmark (Carlsson 2010 §4): a fixed camera path at 1280×720
//! through several scenes, in the variants baseline AOV, baked self-occlusion
//! with stencil culling, pre-calculated volumes, and AOV at ½ and ¼ resolution.
//! Prints min / mean / max GPU frame time (timestamps; wall time where the
//! device has none), fragment-shader invocations and samples passing the
//! stencil per frame, and writes one PNG per scene and variant.
//!
//! ```text
//! cargo run --release -p aobake-runtime --example flythrough -- [--frames N]
//!     [--size WxH] [--out DIR] [--scenes DIR] [--only NAME] [--warmup N]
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

use std::path::PathBuf;
use std::time::Instant;

mod scenes;

use aobake_runtime::*;
use glam::Vec3;
use scenes::{generated_scenes, read_aort, write_aort, Scene};

struct Args {
    frames: u32,
    width: u32,
    height: u32,
    out: PathBuf,
    scenes: Option<PathBuf>,
    only: Option<String>,
    warmup: u32,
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
        warmup: 1,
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
            "--warmup" => a.warmup = v().parse().expect("--warmup N"),
            "--write-scenes" => a.write_scenes = Some(v().into()),
            other => panic!("unknown argument {other}; see the file header for usage"),
        }
    }
    a
}

fn device() -> (wgpu::Device, wgpu::Queue, String) {
    use aobake_shaders::gpu::{request_headless_device, AdapterPreference, DeviceRequest};
    let request = DeviceRequest::new("flythrough::device", AdapterPreference::HardwareFirst)
        .optional(optional_features());
    let gpu = request_headless_device(&request).expect("gpu device");
    let info = gpu.adapter_info;
    (
        gpu.device,
        gpu.queue,
        format!("{} ({:?})", info.name, info.backend),
    )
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
    use aobake_shaders::gpu::{texture_2d, READBACK_TARGET};
    let make = |label, format| texture_2d(&device, label, (w, h), format, READBACK_TARGET);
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
            // `--warmup` frames (default 1: pipeline compilation, volume
            // upload) at the path's start, then the measured path.
            let warm = args.warmup;
            for f in 0..warm + args.frames {
                let k = f.saturating_sub(warm);
                let t = if args.frames > 1 {
                    k as f32 / (args.frames - 1) as f32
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
                if f < warm {
                    continue;
                }
                walls.push(wall);
                times.push(stats.gpu_time_ms.unwrap_or(wall));
                frags += stats.volume_fragments.unwrap_or(0);
                passed += stats.volume_samples_passed;
                if f == warm {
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
