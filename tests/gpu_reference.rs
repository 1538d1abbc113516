//! The WGSL occlusion functions and their Rust references agree on 10,000
//! seeded random (receiver, triangle) cases each: `aov_occlusion` through
//! `cs_eval` and `aov_hardcut_occlusion` through `cs_eval_hardcut` of
//! test_occlusion.wgsl.

mod common;

use aobake::Evaluator;
use aobake_shaders::hardcut::aov_hardcut_occlusion;
use aobake_shaders::reference::aov_occlusion;
use aobake_shaders::{AoParams, TEST_OCCLUSION};
use glam::Vec3;
use wgpu::util::DeviceExt;

/// xorshift64*: deterministic and dependency-free.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32) / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }
    fn vec(&mut self, s: f32) -> Vec3 {
        Vec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = self.vec(1.0);
            if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct EvalCase {
    // keep in sync with EvalCase in test_occlusion.wgsl
    x: [f32; 4],
    n: [f32; 4],
    p0: [f32; 4],
    p1: [f32; 4],
    p2: [f32; 4],
    params: [f32; 4],
}

type Case = (Vec3, Vec3, [Vec3; 3], AoParams);

/// Seeded cases. `hardcut`: delta finite in 7 cases in 8 and comparable to
/// the distance of the triangle.
fn cases(count: usize, hardcut: bool) -> Vec<Case> {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    (0..count)
        .map(|k| {
            let x = rng.vec(1.0);
            let n = rng.unit();
            // Mix of near and far triangles, some small.
            let centre = x + rng.vec(if k % 3 == 0 { 0.5 } else { 2.0 });
            let s = if k % 5 == 0 { 0.05 } else { 1.0 };
            let mut tri = [
                centre + rng.vec(s),
                centre + rng.vec(s),
                centre + rng.vec(s),
            ];
            // Three cases in four face the receiver, so most cases get past the front test.
            let front = (x - tri[0]).dot((tri[1] - tri[0]).cross(tri[2] - tri[0])) > 0.0;
            if !front && k % 4 != 0 {
                tri.swap(1, 2);
            }
            let infinite = if hardcut { k % 8 == 0 } else { k % 2 == 0 };
            // Hard cut: delta between 0.3 and 1.5 times the distance to the
            // triangle's centre, so that the ball cuts most triangles.
            let scale = if hardcut {
                (centre - x).length().max(0.05)
            } else {
                1.0
            };
            let (lo, hi) = if hardcut { (0.3, 1.5) } else { (0.3, 3.0) };
            let params = AoParams {
                inv_max_distance: if infinite {
                    0.0
                } else {
                    1.0 / (scale * rng.range(lo, hi))
                },
                eps_front: 1e-5,
                eps_clip: 1e-4,
                offset: if k % 4 == 0 { 0.0 } else { 5e-4 },
            };
            (x, n, tri, params)
        })
        .collect()
}

fn run_gpu(evaluator: &Evaluator, entry: &str, data: &[EvalCase]) -> Vec<f32> {
    let Evaluator::Gpu { ctx, .. } = evaluator else {
        unreachable!()
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("gpu_reference::module"),
        source: wgpu::ShaderSource::Wgsl(TEST_OCCLUSION.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("gpu_reference::pipeline"),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("gpu_reference::cases"),
        contents: bytemuck::cast_slice(data),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (data.len() * 4) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("gpu_reference::results"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let staging = aobake_shaders::gpu::staging_buffer(device, "gpu_reference::staging", size);
    let bind = aobake_shaders::gpu::bind_group(
        device,
        "gpu_reference::bind",
        &pipeline.get_bind_group_layout(0),
        &[input.as_entire_binding(), output.as_entire_binding()],
    );
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups((data.len() as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &staging, 0, size);
    queue.submit([encoder.finish()]);
    bytemuck::pod_collect_to_vec(&aobake_shaders::gpu::read_buffer(device, &staging).unwrap())
}

fn to_gpu(cs: &[Case]) -> Vec<EvalCase> {
    cs.iter()
        .map(|(x, n, t, p)| EvalCase {
            x: x.extend(0.0).to_array(),
            n: n.extend(0.0).to_array(),
            p0: t[0].extend(0.0).to_array(),
            p1: t[1].extend(0.0).to_array(),
            p2: t[2].extend(0.0).to_array(),
            params: [p.inv_max_distance, p.eps_front, p.eps_clip, p.offset],
        })
        .collect()
}

/// Runs `entry` on the GPU and compares with `cpu` case by case: at least
/// `min_nontrivial` cases above 1e-3, worst difference <= 1e-4.
fn compare(entry: &str, cs: &[Case], cpu: fn(&Case) -> f32, min_nontrivial: usize) {
    let gpu = run_gpu(common::test_gpu(), entry, &to_gpu(cs));
    let mut worst = (0.0f32, 0usize);
    let mut nonzero = 0;
    for (k, c) in cs.iter().enumerate() {
        let want = cpu(c);
        if want > 1e-3 {
            nonzero += 1;
        }
        let e = (want - gpu[k]).abs();
        if !(e <= worst.0) {
            worst = (e, k);
        }
    }
    // The cases must exercise the function, not just its early outs.
    eprintln!(
        "{entry}: {nonzero} of {} cases non-trivial, worst difference {}",
        cs.len(),
        worst.0
    );
    assert!(
        nonzero > min_nontrivial,
        "{entry}: only {nonzero} cases with a non-trivial value"
    );
    assert!(
        worst.0 <= 1e-4,
        "{entry}: case {} differs by {} (cpu {} gpu {})",
        worst.1,
        worst.0,
        cpu(&cs[worst.1]),
        gpu[worst.1]
    );
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn wgsl_matches_reference_on_10k_cases() {
    let cpu = |(x, n, t, p): &Case| aov_occlusion(*x, *n, t[0], t[1], t[2], *p);
    compare("cs_eval", &cases(10_000, false), cpu, 3_000);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn wgsl_hardcut_matches_reference_on_10k_cases() {
    let cs = cases(10_000, true);
    // Most finite-delta cases must actually be cut by the ball: the hard cut
    // differs from the uncut form factor.
    let cut = cs
        .iter()
        .filter(|(x, n, t, p)| {
            let inf = AoParams {
                inv_max_distance: 0.0,
                ..*p
            };
            let (a, b) = (
                aov_hardcut_occlusion(*x, *n, t[0], t[1], t[2], *p),
                aov_hardcut_occlusion(*x, *n, t[0], t[1], t[2], inf),
            );
            a > 1e-3 && (a - b).abs() > 1e-3
        })
        .count();
    eprintln!("cs_eval_hardcut: {cut} cases cut by the ball");
    assert!(cut > 800, "only {cut} cases cut by the ball");
    let cpu = |(x, n, t, p): &Case| aov_hardcut_occlusion(*x, *n, t[0], t[1], t[2], *p);
    compare("cs_eval_hardcut", &cs, cpu, 1_500);
}
