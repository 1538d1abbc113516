//! Writes (sum, max, ray-traced truth) per covered texel as CSV, for fitting the
//! overlap compensation: `cargo run --release --example overlap_data -- OUT.csv SIZE RAYS MODEL...`.
//! AOV with δ = ∞ and the ray tracer with one-sided hits and any distance see the
//! same occluders on the same texels, so the only difference is AOV's neglect of
//! occlusion between occluders.

use aobake::bake::{self, Evaluator, MaxDistance, OccluderScope};
use aobake::raytrace::{Backfaces, RayOptions};
use aobake::{BakeConfig, Stage};
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (out, size, rays) = (&args[1], args[2].parse().unwrap(), args[3].parse().unwrap());
    let mut f = std::io::BufWriter::new(std::fs::File::create(out).unwrap());
    writeln!(f, "model,object,sum,max,coherence,truth").unwrap();
    for model in &args[4..] {
        let scene = aobake::scene::load(std::path::Path::new(model)).unwrap();
        for scope in [OccluderScope::Scene, OccluderScope::SelfOnly] {
            let config = BakeConfig {
                size,
                occluders: scope,
                max_distance: MaxDistance::Infinite,
                ..Default::default()
            };
            let all = bake::scene_occluders(&scene);
            for o in &scene.objects {
                let inputs = bake::object_inputs(&scene, o, &config, None, &all).unwrap();
                let mut on = |_: Stage, _: u64| {};
                let texels = aobake::texel_raster::rasterize(
                    size as usize,
                    size as usize,
                    inputs.receivers.iter().copied(),
                )
                .0;
                let aov = Evaluator::Cpu
                    .evaluate_texels(&texels, &inputs.occluders, inputs.params, &inputs.plan)
                    .unwrap();
                let opts = RayOptions {
                    rays,
                    max_distance: None,
                    backfaces: Backfaces::Ignore,
                    seed: 1,
                };
                let rt = bake::raytrace_object(size, &inputs, &opts, None, &mut on, &|_, _| {});
                for k in 0..aov.covered.len() {
                    if aov.covered[k] && rt.covered[k] {
                        // Coherence |Σ a_i d_i| / Σ a_i, d_i = direction to occluder i's centroid.
                        let (x, n) = (texels.position[k], texels.normal[k]);
                        let mut v = glam::Vec3::ZERO;
                        for t in &inputs.occluders {
                            let a = aobake_shaders::reference::aov_occlusion(
                                x,
                                n,
                                t[0],
                                t[1],
                                t[2],
                                inputs.params,
                            );
                            if a > 0.0 {
                                v += a * ((t[0] + t[1] + t[2]) / 3.0 - x).normalize_or_zero();
                            }
                        }
                        let c = if aov.sum[k] > 0.0 {
                            v.length() / aov.sum[k]
                        } else {
                            1.0
                        };
                        writeln!(
                            f,
                            "{model},{},{},{},{},{}",
                            o.name, aov.sum[k], aov.max[k], c, rt.sum[k]
                        )
                        .unwrap();
                    }
                }
            }
            eprintln!("{model} {scope:?} done");
        }
    }
}
