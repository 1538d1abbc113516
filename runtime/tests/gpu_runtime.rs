//! GPU tests of the runtime that need no baker (lavapipe in CI): the live
//! reference against the CPU reference sum, stencil culling, groups of 255,
//! precomputed volumes against vertex pulling, dynamic objects, upsampling.

mod common;

use aobake_runtime::*;
use aobake_shaders::reference::aov_occlusion;
use aobake_shaders::AoParams;
use common::*;
use glam::{Mat4, Quat, Vec3};

const W: u32 = 192;
const H: u32 = 144;
const DELTA: f32 = 0.6;

fn options(mode: Mode) -> RuntimeOptions {
    RuntimeOptions {
        max_distance: DELTA,
        mode,
        collect_stats: true,
        ..Default::default()
    }
}

fn f16(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let e = ((h >> 10) & 0x1f) as i32;
    let m = (h & 0x3ff) as f32;
    sign * if e == 0 {
        m * 2f32.powi(-24)
    } else {
        (1.0 + m / 1024.0) * 2f32.powi(e - 15)
    }
}

/// Floor, three boxes, a concave "cup" (self-occluding), world triangles.
type Mesh = (Vec<[f32; 3]>, Vec<u32>);

struct Scene {
    meshes: Vec<(Mesh, Mat4)>,
}

fn cup() -> (Vec<[f32; 3]>, Vec<u32>) {
    // An open box (no top), faces pointing inward and outward: 5 inner faces.
    let (p, i) = cube(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 0.8, 0.5));
    // Keep faces 0 (-z), 2 (-y), 3 (+y)... make inward by flipping winding, drop top (+y).
    let mut out_i = Vec::new();
    for f in 0..6 {
        if f == 3 {
            continue; // +y face: the opening
        }
        let q = &i[6 * f..6 * f + 6];
        out_i.extend([q[0], q[2], q[1], q[3], q[5], q[4]]);
    }
    (p, out_i)
}

fn scene() -> Scene {
    let mut meshes = vec![(floor(4.0), Mat4::IDENTITY)];
    meshes.push((
        cube(Vec3::splat(-0.4), Vec3::splat(0.4)),
        translate(-1.0, 0.4, 0.0),
    ));
    meshes.push((
        cube(Vec3::splat(-0.3), Vec3::splat(0.3)),
        Mat4::from_scale_rotation_translation(
            Vec3::splat(1.5),
            Quat::from_rotation_y(0.6),
            Vec3::new(0.3, 0.45, -0.9),
        ),
    ));
    meshes.push((
        cube(Vec3::new(-0.2, 0.0, -1.0), Vec3::new(0.2, 1.2, 1.0)),
        translate(1.3, 0.0, 0.4),
    ));
    meshes.push((cup(), translate(0.0, 0.0, 1.2)));
    Scene { meshes }
}

fn build(gpu: &Gpu, opts: &RuntimeOptions, scene: &Scene, with_maps: bool) -> Runtime {
    build_with_handles(gpu, opts, scene, with_maps).0
}

fn build_with_handles(
    gpu: &Gpu,
    opts: &RuntimeOptions,
    scene: &Scene,
    with_maps: bool,
) -> (Runtime, Vec<MeshHandle>) {
    let mut rt = Runtime::new(&gpu.device, &gpu.queue, opts).unwrap();
    let map = with_maps.then(|| open_map(&mut rt, gpu));
    let mut handles = Vec::new();
    for (mesh, m) in &scene.meshes {
        let h = add(&mut rt, gpu, mesh);
        rt.add_instance(Instance {
            mesh: h,
            transform: *m,
            map,
        });
        handles.push(h);
    }
    (rt, handles)
}

fn world_triangles(scene: &Scene) -> Vec<[Vec3; 3]> {
    let mut out = Vec::new();
    for ((p, i), m) in &scene.meshes {
        for t in i.chunks_exact(3) {
            out.push([0, 1, 2].map(|k| m.transform_point3(Vec3::from(p[t[k] as usize]))));
        }
    }
    out
}

/// The live reference image against Σ aov_occlusion evaluated on the CPU at
/// every 3rd pixel's G-buffer position and normal: the rasterised volumes
/// must cover every pixel where some triangle contributes.
fn check_against_cpu(gpu: &Gpu, camera: &Camera, label: &str) -> (f64, f64) {
    let scene = scene();
    let mut rt = build(gpu, &options(Mode::LiveReference), &scene, false);
    let frame = render(gpu, &mut rt, camera, W, H);
    let pos =
        readback::read_texture_f32(&gpu.device, &gpu.queue, rt.gbuffer_position().unwrap(), 16)
            .unwrap();
    let nrm =
        readback::read_texture_bytes(&gpu.device, &gpu.queue, rt.gbuffer_normal().unwrap(), 8)
            .unwrap();
    let nrm: Vec<u16> = bytemuck::pod_collect_to_vec(&nrm);
    let tris = world_triangles(&scene);
    let params = AoParams::for_scene(1.0, Some(DELTA));
    let mut diffs = Vec::new();
    for k in (0..(W * H) as usize).step_by(3) {
        if pos[4 * k + 3] <= 0.0 {
            continue;
        }
        let x = Vec3::new(pos[4 * k], pos[4 * k + 1], pos[4 * k + 2]);
        let n = Vec3::new(f16(nrm[4 * k]), f16(nrm[4 * k + 1]), f16(nrm[4 * k + 2])).normalize();
        let sum: f32 = tris
            .iter()
            .map(|t| aov_occlusion(x, n, t[0], t[1], t[2], params))
            .sum();
        diffs.push(((1.0 - sum.clamp(0.0, 1.0)) - frame.ao[k]).abs() as f64);
    }
    diffs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let p99 = diffs[diffs.len() * 99 / 100];
    let max = *diffs.last().unwrap();
    let occluded = frame
        .ao
        .iter()
        .zip(&frame.covered)
        .filter(|(a, c)| **c && **a < 0.95)
        .count();
    eprintln!("{label}: {} pixels, mean |gpu - cpu| {mean:.2e}, p99 {p99:.2e}, max {max:.2e}, {occluded} pixels with accessibility < 0.95", diffs.len());
    assert!(
        occluded > 500,
        "{label}: the scene shows too little occlusion ({occluded} pixels)"
    );
    (mean, p99)
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn live_reference_matches_cpu_sum_outside_and_inside_volumes() {
    let gpu = gpu();
    let outside = camera(Vec3::new(2.5, 3.0, 4.5), Vec3::new(0.0, 0.3, 0.0), W, H);
    let (mean, p99) = check_against_cpu(&gpu, &outside, "camera outside");
    assert!(
        mean < 1e-3 && p99 < 1e-2,
        "camera outside: mean {mean}, p99 {p99}"
    );
    // Camera 0.2 above the floor (δ = 0.6): inside the floor's volumes and
    // next to the tall box, whose volumes cross the near plane.
    let inside = camera(Vec3::new(0.6, 0.2, 1.8), Vec3::new(1.3, 0.3, 0.0), W, H);
    let (mean, p99) = check_against_cpu(&gpu, &inside, "camera inside volumes");
    assert!(
        mean < 1e-3 && p99 < 1e-2,
        "camera inside: mean {mean}, p99 {p99}"
    );
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn finite_far_plane_cutting_volumes() {
    let gpu = gpu();
    let scene = scene();
    let eye = Vec3::new(2.5, 3.0, 4.5);
    let target = Vec3::new(0.0, 0.3, 0.0);
    let infinite = camera(eye, target, W, H);
    // Far plane just behind the scene's far side, through the floor's volumes.
    let far = (eye - Vec3::new(-1.5, 0.0, -2.0)).length();
    let finite = Camera {
        view: infinite.view,
        proj: Mat4::perspective_rh(0.9, W as f32 / H as f32, 0.05, far),
    };
    let mut rt = build(&gpu, &options(Mode::LiveReference), &scene, false);
    let a = render(&gpu, &mut rt, &infinite, W, H);
    let b = render(&gpu, &mut rt, &finite, W, H);
    let (mean, p99, n) = diff_stats(&a, &b);
    let max = (0..a.ao.len())
        .filter(|&k| a.covered[k] && b.covered[k])
        .map(|k| (a.ao[k] - b.ao[k]).abs())
        .fold(0.0, f32::max);
    eprintln!(
        "finite far plane (unclipped_depth = {}): {n} pixels, mean {mean:.2e}, p99 {p99:.2e}, max {max:.2e}",
        rt.unclipped_depth()
    );
    assert!(
        rt.unclipped_depth(),
        "lavapipe is expected to offer DEPTH_CLIP_CONTROL"
    );
    // Clipped volume back faces lose whole contributions near the far plane
    // (measured with unclipped depth forced off: mean 2.4e-5 but single
    // pixels off by far more than 1e-3).
    assert!(max < 1e-3, "mean {mean}, p99 {p99}, max {max}");
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn stencil_culling_runs_fewer_fragments() {
    let gpu = gpu();
    let scene = scene();
    let cam = camera(Vec3::new(2.5, 3.0, 4.5), Vec3::new(0.0, 0.3, 0.0), W, H);
    let mut culled = build(&gpu, &options(Mode::Composite), &scene, true);
    let mut baseline = build(&gpu, &options(Mode::LiveReference), &scene, true);
    let c = render(&gpu, &mut culled, &cam, W, H).stats.unwrap();
    let b = render(&gpu, &mut baseline, &cam, W, H).stats.unwrap();
    let (cf, bf) = (
        c.volume_fragments.expect("pipeline statistics"),
        b.volume_fragments.unwrap(),
    );
    let (cs, bs) = (c.volume_samples_passed, b.volume_samples_passed);
    eprintln!("volume pass, pipeline statistics fragment invocations: culled {cf}, baseline {bf} ({:.1} %)", 100.0 * cf as f64 / bf as f64);
    eprintln!("volume pass, samples passing depth+stencil (occlusion query): culled {cs}, baseline {bs} ({:.1} %)", 100.0 * cs as f64 / bs as f64);
    // The stencil test must reject fragments: strictly fewer pass it.
    assert!(
        cs > 0 && cs < bs,
        "samples passed: culled {cs} vs baseline {bs}"
    );
    // Invocations can never grow; on lavapipe they stay equal because
    // llvmpipe counts before its depth/stencil test (see FrameStats docs).
    assert!(cf <= bf, "invocations: culled {cf} vs baseline {bf}");
    if gpu.info.device_type != wgpu::DeviceType::Cpu {
        assert!(
            cf < bf,
            "a hardware gpu should skip stencil-rejected fragments: {cf} vs {bf}"
        );
    }
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn six_hundred_objects_in_three_stencil_groups_match_the_reference() {
    let gpu = gpu();
    // 600 cubes (convex: no self-occlusion, so an all-open map is exact) on a
    // floor. Objects i, i + 255 and i + 510 share a local stencil id and stand
    // side by side, so a missing re-fill would cull their mutual occlusion.
    let mut meshes = vec![(floor(6.0), Mat4::IDENTITY)];
    for i in 0..600usize {
        let (cell, g) = (i % 255, i / 255);
        let (cx, cz) = ((cell % 16) as f32, (cell / 16) as f32);
        let x = -5.0 + cx * 0.66 + g as f32 * 0.2;
        let z = -5.0 + cz * 0.66;
        let s = 0.07 + 0.02 * ((i * 7) % 5) as f32;
        meshes.push((cube(Vec3::splat(-s), Vec3::splat(s)), translate(x, s, z)));
    }
    let scene = Scene { meshes };
    let cam = camera(Vec3::new(0.0, 5.0, 6.5), Vec3::new(0.0, 0.0, -1.0), W, H);
    let opts = RuntimeOptions {
        max_distance: 0.25,
        ..options(Mode::Composite)
    };
    let mut rt = build(&gpu, &opts, &scene, true);
    let (_, groups) = rt.stencil_slots();
    assert_eq!(groups, 3, "601 baked objects");
    let a = render(&gpu, &mut rt, &cam, W, H);
    let mut reference = build(
        &gpu,
        &RuntimeOptions {
            mode: Mode::LiveReference,
            ..opts.clone()
        },
        &scene,
        true,
    );
    let b = render(&gpu, &mut reference, &cam, W, H);
    let (mean, p99, n) = diff_stats(&a, &b);
    let max = (0..a.ao.len())
        .filter(|&k| a.covered[k])
        .map(|k| (a.ao[k] - b.ao[k]).abs())
        .fold(0.0, f32::max);
    let occluded =
        a.ao.iter()
            .zip(&a.covered)
            .filter(|(v, c)| **c && **v < 0.95)
            .count();
    eprintln!("600 objects: {n} pixels, mean {mean:.2e}, p99 {p99:.2e}, max {max:.2e}, {occluded} occluded pixels; fragments culled {:?} reference {:?}",
        a.stats.unwrap().volume_fragments, b.stats.unwrap().volume_fragments);
    let bad: Vec<(usize, f32, f32)> = (0..a.ao.len())
        .filter(|&k| a.covered[k] && (a.ao[k] - b.ao[k]).abs() > 1e-3)
        .map(|k| (k, a.ao[k], b.ao[k]))
        .collect();
    eprintln!(
        "{} pixels differ: {:?}",
        bad.len(),
        &bad[..bad.len().min(10)]
    );
    assert!(occluded > 300, "too little occlusion to test ({occluded})");
    assert!(max < 1e-3, "composite vs reference: max {max}");
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn precomputed_volumes_equal_vertex_pulling() {
    let gpu = gpu();
    let mut scene = scene();
    // A non-uniformly scaled instance (precomputed falls back to pulling for it).
    scene.meshes.push((
        cube(Vec3::splat(-0.2), Vec3::splat(0.2)),
        Mat4::from_scale_rotation_translation(
            Vec3::new(1.0, 2.0, 1.0),
            Quat::IDENTITY,
            Vec3::new(-1.2, 0.4, 1.4),
        ),
    ));
    let cam = camera(Vec3::new(2.5, 3.0, 4.5), Vec3::new(0.0, 0.3, 0.0), W, H);
    let mut frames = Vec::new();
    for source in [VolumeSource::Precomputed, VolumeSource::VertexPulling] {
        let opts = RuntimeOptions {
            volume_source: source,
            ..options(Mode::LiveReference)
        };
        let (mut rt, handles) = build_with_handles(&gpu, &opts, &scene, false);
        frames.push(render(&gpu, &mut rt, &cam, W, H));
        // A deforming mesh: move the cup's vertices; both sources must follow.
        let cup_mesh = handles[4];
        let (p, _) = cup();
        let moved: Vec<[f32; 3]> = p.iter().map(|v| [v[0] * 1.2, v[1], v[2] * 0.8]).collect();
        rt.update_positions(&gpu.queue, cup_mesh, &moved).unwrap();
        frames.push(render(&gpu, &mut rt, &cam, W, H));
    }
    for (k, what) in [(0, "rigid"), (1, "deformed")] {
        let (a, b) = (&frames[k], &frames[k + 2]);
        let (mean, p99, n) = diff_stats(a, b);
        let max = (0..a.ao.len())
            .filter(|&i| a.covered[i])
            .map(|i| (a.ao[i] - b.ao[i]).abs())
            .fold(0.0, f32::max);
        let (sa, sb) = (
            a.stats.unwrap().volume_samples_passed,
            b.stats.unwrap().volume_samples_passed,
        );
        eprintln!("precomputed vs pulled ({what}): {n} pixels, mean {mean:.2e}, p99 {p99:.2e}, max {max:.2e}; samples passed {sa} vs {sb}");
        assert!(mean < 1e-5 && max < 2e-3, "{what}: mean {mean}, max {max}");
    }
    let (m, _, _) = diff_stats(&frames[0], &frames[1]);
    assert!(m > 1e-4, "the deformation must change the image ({m})");
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn dynamic_objects_get_live_self_occlusion() {
    let gpu = gpu();
    let scene = scene();
    let cam = camera(Vec3::new(0.5, 2.2, 3.2), Vec3::new(0.0, 0.2, 1.2), W, H);
    // Everything baked with an all-open map except the cup, which is dynamic.
    let build_mixed = |cup_map: bool| {
        let mut rt = Runtime::new(&gpu.device, &gpu.queue, &options(Mode::Composite)).unwrap();
        let open = open_map(&mut rt, &gpu);
        for (k, (mesh, m)) in scene.meshes.iter().enumerate() {
            let h = add(&mut rt, &gpu, mesh);
            let map = if k == 4 && !cup_map { None } else { Some(open) };
            rt.add_instance(Instance {
                mesh: h,
                transform: *m,
                map,
            });
        }
        rt
    };
    let dynamic = render(&gpu, &mut build_mixed(false), &cam, W, H);
    let wrong = render(&gpu, &mut build_mixed(true), &cam, W, H);
    let reference = render(
        &gpu,
        &mut build(&gpu, &options(Mode::LiveReference), &scene, false),
        &cam,
        W,
        H,
    );
    let (mean, p99, _) = diff_stats(&dynamic, &reference);
    let (mean_wrong, _, _) = diff_stats(&wrong, &reference);
    eprintln!("dynamic cup vs reference: mean {mean:.2e}, p99 {p99:.2e}; cup with an open map instead: mean {mean_wrong:.2e}");
    assert!(mean < 1e-4 && p99 < 1e-3, "mean {mean}, p99 {p99}");
    assert!(
        mean_wrong > 10.0 * mean.max(1e-5),
        "the cup's self-occlusion must be visible ({mean_wrong})"
    );
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn reduced_resolution_stays_close_to_full() {
    let gpu = gpu();
    let scene = scene();
    let cam = camera(Vec3::new(2.5, 3.0, 4.5), Vec3::new(0.0, 0.3, 0.0), W, H);
    let mut rt = build(&gpu, &options(Mode::LiveReference), &scene, false);
    let full = render(&gpu, &mut rt, &cam, W, H);
    for (res, tol) in [(Resolution::Half, 0.02), (Resolution::Quarter, 0.04)] {
        rt.set_options(&RuntimeOptions {
            resolution: res,
            ..options(Mode::LiveReference)
        })
        .unwrap();
        let f = render(&gpu, &mut rt, &cam, W, H);
        let (mean, p99, _) = diff_stats(&full, &f);
        eprintln!(
            "{res:?} vs full: mean {mean:.4}, p99 {p99:.4}; fragments {:?} vs {:?}",
            f.stats.unwrap().volume_fragments,
            full.stats.unwrap().volume_fragments
        );
        assert!(mean < tol, "{res:?}: mean {mean}");
        assert!(f.stats.unwrap().volume_fragments < full.stats.unwrap().volume_fragments);
    }
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn overdraw_view_counts_fragments() {
    let gpu = gpu();
    let scene = scene();
    let cam = camera(Vec3::new(2.5, 3.0, 4.5), Vec3::new(0.0, 0.3, 0.0), W, H);
    let opts = RuntimeOptions {
        debug_overdraw: true,
        ..options(Mode::LiveReference)
    };
    let mut rt = build(&gpu, &opts, &scene, false);
    let f = render(&gpu, &mut rt, &cam, W, H);
    let total: f64 =
        f.ao.iter()
            .zip(&f.covered)
            .filter(|(_, c)| **c)
            .map(|(v, _)| *v as f64)
            .sum();
    assert!(
        f.ao.iter().all(|v| v.fract() == 0.0),
        "counts are whole numbers"
    );
    let frags = f.stats.unwrap().volume_fragments.unwrap() as f64;
    eprintln!("overdraw: {total} counted on covered pixels, {frags} fragment invocations");
    // Every invocation on a covered pixel adds 1; invocations on background
    // pixels (discarded in the AO shader, counted here) and helper lanes make
    // the statistics at least as large.
    assert!(total > 0.0 && total <= frags);
}
