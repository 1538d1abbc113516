//! The runtime compositor against baked maps (issue #4): baked self-occlusion
//! with stencil-culled inter-object AOV must match full live AOV (every
//! volume, no maps, no culling) within mean |Δ| 0.01 and p99 0.05 at 1024²
//! maps on boxes on a floor, a staircase, the Cornell box and the sample room;
//! half resolution must stay within mean 0.02 of full; and a golden image of
//! the lit composite.
//!
//! Maps are baked here with the baker's CPU backend (`SceneBake::bake_object` →
//! `Evaluator::Cpu` → push-pull), exactly what `aobake bake` writes into the
//! EXR, then handed to the runtime as raw texels with the bake UVs.

mod common;
mod composite_scenes;

use std::path::Path;

use aobake::{AnalyticOptions, Backend, BakeConfig, Evaluator, Falloff, MaxDistance, Occlusion};
use aobake_runtime as rt;
use composite_scenes::{boxes_scene, stairs_scene, tmp_dir};
use glam::{Mat4, Vec3};

const MAP_SIZE: u32 = 1024;
const W: u32 = 256;
const H: u32 = 192;

struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
}

fn gpu() -> Gpu {
    use aobake_shaders::gpu::{request_headless_device, AdapterPreference, DeviceRequest};
    let request = DeviceRequest::new("runtime_composite::device", AdapterPreference::CpuFirst)
        .optional(rt::optional_features());
    let gpu = request_headless_device(&request)
    .unwrap_or_else(|e| {
        panic!("{e}: install mesa-vulkan-drivers, or set AOBAKE_SKIP_GPU_TESTS=1 to report GPU tests as ignored")
    });
    Gpu {
        device: gpu.device,
        queue: gpu.queue,
    }
}

/// One baked object: merged mesh in world space (first instance), map, and
/// the extra instances relative to the first.
struct Baked {
    positions: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    indices: Vec<u32>,
    map: Vec<f32>,
    instances: Vec<Mat4>,
    object_size: f32,
}

fn bake_scene(path: &Path, delta: f32, falloff: Falloff) -> Vec<Baked> {
    let config = BakeConfig {
        input: path.to_path_buf(),
        size: common::map_size(MAP_SIZE),
        max_distance: MaxDistance::World(delta),
        occlusion: Occlusion::Analytic(AnalyticOptions {
            backend: Backend::Cpu,
            falloff,
            ..Default::default()
        }),
        ..Default::default()
    };
    let scene = aobake::stages::load::load(path).unwrap();
    let t = std::time::Instant::now();
    let out: Vec<Baked> = scene
        .objects
        .iter()
        .map(|o| {
            let baked = aobake::pipeline::SceneBake::new(&scene, &config, &Evaluator::Cpu)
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
            Baked {
                positions,
                uvs,
                indices,
                map,
                instances: o.instances.iter().map(|m| *m * first_inv).collect(),
                object_size: inputs.object_size,
            }
        })
        .collect();
    eprintln!(
        "{}: baked {} objects at {MAP_SIZE}² in {:.1} s",
        path.display(),
        out.len(),
        t.elapsed().as_secs_f64()
    );
    out
}

struct Image {
    ao: Vec<f32>,
    color: Vec<u8>,
    covered: Vec<bool>,
}

fn render(gpu: &Gpu, baked: &[Baked], opts: &rt::RuntimeOptions, camera: &rt::Camera) -> Image {
    let mut r = rt::Runtime::new(&gpu.device, &gpu.queue, opts).unwrap();
    for b in baked {
        let mesh = r
            .add_mesh(
                &gpu.device,
                &rt::MeshData {
                    positions: &b.positions,
                    normals: &[],
                    uvs: &b.uvs,
                    indices: &b.indices,
                },
            )
            .unwrap();
        let map = r
            .add_map(
                &gpu.device,
                &gpu.queue,
                &rt::MapData {
                    texels: &b.map,
                    width: MAP_SIZE,
                    height: MAP_SIZE,
                    max_distance: Some(opts.max_distance),
                },
            )
            .unwrap();
        for &m in &b.instances {
            r.add_instance(rt::Instance {
                mesh,
                transform: m,
                map: Some(map),
            });
        }
    }
    use aobake_shaders::gpu::{texture_2d, READBACK_TARGET};
    let make = |label, format| texture_2d(&gpu.device, label, (W, H), format, READBACK_TARGET);
    let ao = make("test::ao", rt::AO_FORMAT);
    let color = make("test::color", opts.color_format);
    let (aov, cv) = (
        ao.create_view(&Default::default()),
        color.create_view(&Default::default()),
    );
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    r.render(
        &gpu.device,
        &gpu.queue,
        &mut encoder,
        camera,
        &rt::Targets {
            ao: &aov,
            color: &cv,
            width: W,
            height: H,
        },
    )
    .unwrap();
    gpu.queue.submit([encoder.finish()]);
    let pos =
        rt::readback::read_texture_f32(&gpu.device, &gpu.queue, r.gbuffer_position().unwrap(), 16)
            .unwrap();
    Image {
        ao: rt::readback::read_texture_f32(&gpu.device, &gpu.queue, &ao, 4).unwrap(),
        color: rt::readback::read_texture_bytes(&gpu.device, &gpu.queue, &color, 4).unwrap(),
        covered: pos.chunks_exact(4).map(|p| p[3] > 0.0).collect(),
    }
}

/// Mean, p99 of |a − b| on covered pixels, and the covered count.
fn diff(a: &Image, b: &Image) -> (f64, f64, usize) {
    let mut d: Vec<f64> = (0..a.ao.len())
        .filter(|&k| a.covered[k] && b.covered[k])
        .map(|k| (a.ao[k] - b.ao[k]).abs() as f64)
        .collect();
    d.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    (mean, d[(d.len() * 99 / 100).min(d.len() - 1)], d.len())
}

fn occluded_fraction(a: &Image) -> f64 {
    let c = a.covered.iter().filter(|&&c| c).count();
    (0..a.ao.len())
        .filter(|&k| a.covered[k] && a.ao[k] < 0.9)
        .count() as f64
        / c as f64
}

fn options(delta: f32, size: f32, mode: rt::Mode, falloff: Falloff) -> rt::RuntimeOptions {
    rt::RuntimeOptions {
        max_distance: delta,
        falloff,
        epsilon_size: size,
        mode,
        ..Default::default()
    }
}

fn cam(eye: Vec3, target: Vec3) -> rt::Camera {
    rt::Camera::look_at(eye, target, Vec3::Y, 0.9, W as f32 / H as f32, 0.02)
}

/// Composite vs live reference and half vs full on one scene.
fn check_scene(
    name: &str,
    baked: &[Baked],
    delta: f32,
    falloff: Falloff,
    camera: &rt::Camera,
) -> (Image, Image) {
    let gpu = gpu();
    let size = baked.iter().map(|b| b.object_size).fold(0.0, f32::max);
    let reference = render(
        &gpu,
        baked,
        &options(delta, size, rt::Mode::LiveReference, falloff),
        camera,
    );
    let composite = render(
        &gpu,
        baked,
        &options(delta, size, rt::Mode::Composite, falloff),
        camera,
    );
    let half = render(
        &gpu,
        baked,
        &rt::RuntimeOptions {
            resolution: rt::Resolution::Half,
            ..options(delta, size, rt::Mode::Composite, falloff)
        },
        camera,
    );
    // How much the maps carry: the same composite with every map fully open.
    let open: Vec<Baked> = baked
        .iter()
        .map(|b| Baked {
            map: vec![1.0; b.map.len()],
            instances: b.instances.clone(),
            positions: b.positions.clone(),
            uvs: b.uvs.clone(),
            indices: b.indices.clone(),
            object_size: b.object_size,
        })
        .collect();
    let without_maps = render(
        &gpu,
        &open,
        &options(delta, size, rt::Mode::Composite, falloff),
        camera,
    );
    let (self_mean, self_p99, _) = diff(&without_maps, &reference);
    eprintln!("{name}: baked self-occlusion carries mean {self_mean:.4}, p99 {self_p99:.4} of the reference (composite with open maps vs reference)");
    let (mean, p99, n) = diff(&composite, &reference);
    let (hmean, hp99, _) = diff(&half, &composite);
    let occl = occluded_fraction(&reference);
    eprintln!("{name}: {n} pixels, {:.1} % with accessibility < 0.9; composite vs live reference: mean {mean:.4}, p99 {p99:.4}; half vs full: mean {hmean:.4}, p99 {hp99:.4}", 100.0 * occl);
    if std::env::var("AOBAKE_DEBUG_DIFF").is_ok() {
        let img = image::GrayImage::from_fn(W, H, |x, y| {
            let k = (y * W + x) as usize;
            image::Luma([((composite.ao[k] - reference.ao[k]).abs() * 2550.0).min(255.0) as u8])
        });
        img.save(tmp_dir().join(format!("{}-diff.png", name.replace(' ', "_"))))
            .unwrap();
        let img = image::GrayImage::from_fn(W, H, |x, y| {
            image::Luma([(reference.ao[(y * W + x) as usize] * 255.0) as u8])
        });
        img.save(tmp_dir().join(format!("{}-ref.png", name.replace(' ', "_"))))
            .unwrap();
    }
    assert!(n > (W * H / 3) as usize, "{name}: only {n} covered pixels");
    assert!(occl > 0.05, "{name}: too little occlusion to test ({occl})");
    assert!(
        mean < 0.01 && p99 < 0.05,
        "{name}: composite vs reference mean {mean}, p99 {p99}"
    );
    assert!(hmean < 0.02, "{name}: half vs full mean {hmean}");
    (composite, reference)
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn boxes_on_floor_composite_matches_live_reference_and_golden() {
    let delta = 0.5;
    let baked = bake_scene(&boxes_scene(), delta, Falloff::Linear);
    let (image, _) = check_scene(
        "boxes on a floor",
        &baked,
        delta,
        Falloff::Linear,
        &cam(Vec3::new(2.2, 2.4, 3.2), Vec3::new(0.0, 0.3, 0.0)),
    );
    golden("runtime_boxes", &image.color);
}

/// The hard cut in both halves: maps baked with `Falloff::HardCut` composite
/// onto the runtime's live hard-cut term as the linear ones do onto g_P, and
/// the hard cut is darker than g_P on the same scene (it is not a no-op).
#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn boxes_on_floor_hard_cut_composite_matches_live_reference() {
    let delta = 0.5;
    let camera = cam(Vec3::new(2.2, 2.4, 3.2), Vec3::new(0.0, 0.3, 0.0));
    let hard = bake_scene(&boxes_scene(), delta, Falloff::HardCut);
    let (_, hard_reference) = check_scene(
        "boxes on a floor, hard cut",
        &hard,
        delta,
        Falloff::HardCut,
        &camera,
    );
    let linear = bake_scene(&boxes_scene(), delta, Falloff::Linear);
    let (_, linear_reference) =
        check_scene("boxes on a floor", &linear, delta, Falloff::Linear, &camera);
    let mean = |i: &Image| i.ao.iter().map(|&v| v as f64).sum::<f64>() / i.ao.len() as f64;
    let (h, l) = (mean(&hard_reference), mean(&linear_reference));
    eprintln!("mean live accessibility: hard cut {h:.4}, g_P {l:.4}");
    assert!(
        h < l - 0.002,
        "the hard cut should be darker than g_P: {h} vs {l}"
    );
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn staircase_composite_matches_live_reference() {
    let delta = 0.4;
    let baked = bake_scene(&stairs_scene(), delta, Falloff::Linear);
    check_scene(
        "staircase",
        &baked,
        delta,
        Falloff::Linear,
        &cam(Vec3::new(-1.2, 2.2, 2.6), Vec3::new(1.0, 0.6, 0.0)),
    );
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn cornell_box_composite_matches_live_reference() {
    let path = common::shared("cornell-box/cornell-box-original.glb");
    let scene = aobake::stages::load::load(&path).unwrap();
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    eprintln!(
        "cornell box bounds {lo:?} .. {hi:?}, {} objects",
        scene.objects.len()
    );
    let delta = 1.0;
    let baked = bake_scene(&path, delta, Falloff::Linear);
    let c = (lo + hi) * 0.5;
    // From in front of the open side (+z).
    let eye = Vec3::new(c.x, c.y + 0.1, hi.z + 1.8);
    check_scene(
        "cornell box",
        &baked,
        delta,
        Falloff::Linear,
        &cam(eye, Vec3::new(c.x, c.y - 0.1, lo.z)),
    );
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn sample_room_composite_matches_live_reference() {
    let path = common::shared("sample-room/sample-room.glb");
    let scene = aobake::stages::load::load(&path).unwrap();
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    eprintln!(
        "sample room bounds {lo:?} .. {hi:?}, {} objects",
        scene.objects.len()
    );
    let delta = 2.0;
    let baked = bake_scene(&path, delta, Falloff::Linear);
    let c = (lo + hi) * 0.5;
    let e = hi - lo;
    let eye = c + Vec3::new(0.35 * e.x, -0.2 * e.y, 0.35 * e.z);
    check_scene(
        "sample room",
        &baked,
        delta,
        Falloff::Linear,
        &cam(eye, Vec3::new(c.x, lo.y, c.z)),
    );
}

/// Compares an RGBA8 image with `tests/golden/<name>.png`: mean |Δ| ≤ 1/255 and
/// 99th percentile ≤ 6/255 per channel. On failure writes the actual image and
/// a diff image to `target/test-output/`. `AOBAKE_BLESS=1` rewrites the golden.
fn golden(name: &str, rgba: &[u8]) {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    let actual = image::RgbaImage::from_raw(W, H, rgba.to_vec()).unwrap();
    if std::env::var("AOBAKE_BLESS").is_ok_and(|v| v == "1") {
        actual.save(&golden).unwrap();
        eprintln!("blessed {}", golden.display());
        return;
    }
    let want = image::open(&golden)
        .unwrap_or_else(|e| {
            panic!(
                "{e}: {} (run with AOBAKE_BLESS=1 to create it)",
                golden.display()
            )
        })
        .to_rgba8();
    assert_eq!(want.dimensions(), (W, H), "golden size");
    let mut d: Vec<u8> = actual
        .as_raw()
        .iter()
        .zip(want.as_raw())
        .map(|(a, b)| a.abs_diff(*b))
        .collect();
    let diff_img = image::RgbaImage::from_fn(W, H, |x, y| {
        let k = 4 * (y * W + x) as usize;
        let m = d[k].max(d[k + 1]).max(d[k + 2]).saturating_mul(8);
        image::Rgba([m, m, m, 255])
    });
    let mean = d.iter().map(|&v| v as f64).sum::<f64>() / d.len() as f64;
    d.sort_unstable();
    let p99 = d[d.len() * 99 / 100];
    eprintln!("golden {name}: mean |Δ| {mean:.3}/255, p99 {p99}/255");
    if mean > 1.0 || p99 > 6 {
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-output");
        std::fs::create_dir_all(&out).unwrap();
        actual.save(out.join(format!("{name}-actual.png"))).unwrap();
        diff_img.save(out.join(format!("{name}-diff.png"))).unwrap();
        panic!("golden {name}: mean {mean:.3}/255, p99 {p99}/255; wrote {}/{name}-actual.png and -diff.png", out.display());
    }
}
