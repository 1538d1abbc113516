//! Shared helpers of the runtime GPU tests: the test device (lavapipe first,
//! through `aobake_shaders::gpu`), generated scenes, targets and readback,
//! image statistics.
#![allow(dead_code, unreachable_pub, missing_docs)]

use aobake_runtime::*;
use glam::{Mat4, Vec3};

pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

/// The test device: the CPU adapter (lavapipe) first, honouring `WGPU_BACKEND`
/// and `WGPU_ADAPTER_NAME`, with the runtime's optional features it has.
/// Panics without an adapter (set AOBAKE_SKIP_GPU_TESTS=1 to report GPU tests
/// as ignored instead).
pub fn gpu() -> Gpu {
    use aobake_shaders::gpu::{request_headless_device, AdapterPreference, DeviceRequest};
    let request = DeviceRequest::new("runtime-tests::device", AdapterPreference::CpuFirst)
        .optional(optional_features());
    let gpu = request_headless_device(&request).unwrap_or_else(|e| {
        panic!("{e}: GPU tests need a Vulkan driver (apt-get install mesa-vulkan-drivers), or set AOBAKE_SKIP_GPU_TESTS=1 to report them as ignored")
    });
    let info = gpu.adapter_info;
    eprintln!(
        "test gpu: {} ({:?}), features {:?}",
        info.name,
        info.backend,
        gpu.device.features()
    );
    Gpu {
        device: gpu.device,
        queue: gpu.queue,
        info,
    }
}

/// A `width`×`height` render target that can be read back.
pub fn target(
    gpu: &Gpu,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    use aobake_shaders::gpu::{texture_2d, READBACK_TARGET};
    texture_2d(&gpu.device, label, (width, height), format, READBACK_TARGET)
}

pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Accessibility per pixel.
    pub ao: Vec<f32>,
    /// RGBA8 lit composite.
    pub color: Vec<u8>,
    /// Covered pixels (position.w > 0).
    pub covered: Vec<bool>,
    pub stats: Option<FrameStats>,
}

/// Renders one frame and reads back the AO, colour and coverage.
pub fn render(gpu: &Gpu, rt: &mut Runtime, camera: &Camera, width: u32, height: u32) -> Frame {
    let make = |label, format| target(gpu, label, (width, height), format);
    let ao = make("test::ao", AO_FORMAT);
    let color = make("test::color", rt.options().color_format);
    let (aov, cv) = (
        ao.create_view(&Default::default()),
        color.create_view(&Default::default()),
    );
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    rt.render(
        &gpu.device,
        &gpu.queue,
        &mut encoder,
        camera,
        &Targets {
            ao: &aov,
            color: &cv,
            width,
            height,
        },
    )
    .unwrap();
    gpu.queue.submit([encoder.finish()]);
    let stats = rt
        .options()
        .collect_stats
        .then(|| rt.read_stats(&gpu.device, &gpu.queue).unwrap());
    if let Some(e) = pollster::block_on(scope.pop()) {
        panic!("validation error: {e}");
    }
    let aovals = readback::read_texture_f32(&gpu.device, &gpu.queue, &ao, 4).unwrap();
    let colv = readback::read_texture_bytes(&gpu.device, &gpu.queue, &color, 4).unwrap();
    let pos =
        readback::read_texture_f32(&gpu.device, &gpu.queue, rt.gbuffer_position().unwrap(), 16)
            .unwrap();
    let covered = pos.chunks_exact(4).map(|p| p[3] > 0.0).collect();
    Frame {
        width,
        height,
        ao: aovals,
        color: colv,
        covered,
        stats,
    }
}

/// Mean and 99th percentile of |a − b| over covered pixels.
pub fn diff_stats(a: &Frame, b: &Frame) -> (f64, f64, usize) {
    let mut d: Vec<f64> = (0..a.ao.len())
        .filter(|&k| a.covered[k] && b.covered[k])
        .map(|k| (a.ao[k] - b.ao[k]).abs() as f64)
        .collect();
    assert!(!d.is_empty(), "no covered pixels");
    d.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let p99 = d[((d.len() as f64 * 0.99) as usize).min(d.len() - 1)];
    (mean, p99, d.len())
}

/// Mean accessibility over covered pixels.
pub fn mean_ao(f: &Frame) -> f64 {
    let v: Vec<f64> = (0..f.ao.len())
        .filter(|&k| f.covered[k])
        .map(|k| f.ao[k] as f64)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// An axis-aligned box, outward faces (CCW seen from outside), 12 triangles.
pub fn cube(lo: Vec3, hi: Vec3) -> (Vec<[f32; 3]>, Vec<u32>) {
    let c = |x: f32, y: f32, z: f32| [x, y, z];
    let (a, b) = (lo, hi);
    let faces = [
        [
            c(a.x, a.y, a.z),
            c(a.x, b.y, a.z),
            c(b.x, b.y, a.z),
            c(b.x, a.y, a.z),
        ],
        [
            c(a.x, a.y, b.z),
            c(b.x, a.y, b.z),
            c(b.x, b.y, b.z),
            c(a.x, b.y, b.z),
        ],
        [
            c(a.x, a.y, a.z),
            c(b.x, a.y, a.z),
            c(b.x, a.y, b.z),
            c(a.x, a.y, b.z),
        ],
        [
            c(a.x, b.y, a.z),
            c(a.x, b.y, b.z),
            c(b.x, b.y, b.z),
            c(b.x, b.y, a.z),
        ],
        [
            c(a.x, a.y, a.z),
            c(a.x, a.y, b.z),
            c(a.x, b.y, b.z),
            c(a.x, b.y, a.z),
        ],
        [
            c(b.x, a.y, a.z),
            c(b.x, b.y, a.z),
            c(b.x, b.y, b.z),
            c(b.x, a.y, b.z),
        ],
    ];
    let (mut p, mut i) = (Vec::new(), Vec::new());
    for f in faces {
        let base = p.len() as u32;
        p.extend(f);
        i.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    (p, i)
}

/// A floor quad in the y = 0 plane facing +y, half-size `r`.
pub fn floor(r: f32) -> (Vec<[f32; 3]>, Vec<u32>) {
    (
        vec![[-r, 0.0, -r], [-r, 0.0, r], [r, 0.0, r], [r, 0.0, -r]],
        vec![0, 1, 2, 0, 2, 3],
    )
}

pub fn add(rt: &mut Runtime, gpu: &Gpu, (p, i): &(Vec<[f32; 3]>, Vec<u32>)) -> MeshHandle {
    rt.add_mesh(
        &gpu.device,
        &MeshData {
            positions: p,
            normals: &[],
            uvs: &[],
            indices: i,
        },
    )
    .unwrap()
}

/// A 1×1 map of accessibility 1 (a convex object occludes nothing of itself).
pub fn open_map(rt: &mut Runtime, gpu: &Gpu) -> MapHandle {
    rt.add_map(
        &gpu.device,
        &gpu.queue,
        &MapData {
            texels: &[1.0],
            width: 1,
            height: 1,
            max_distance: None,
        },
    )
    .unwrap()
}

pub fn camera(eye: Vec3, target: Vec3, w: u32, h: u32) -> Camera {
    Camera::look_at(eye, target, Vec3::Y, 0.9, w as f32 / h as f32, 0.05)
}

pub fn translate(x: f32, y: f32, z: f32) -> Mat4 {
    Mat4::from_translation(Vec3::new(x, y, z))
}
