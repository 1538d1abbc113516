//! Writes (sum, largest group sum, ray-traced truth) per covered texel as CSV, for fitting the
//! overlap compensation: `cargo run --release --example overlap_data -- OUT.csv SIZE RAYS DIST MODEL...`
//! (DIST as `--max-distance`: inf, 10%, 0.5). AOV with δ = ∞ and the ray tracer
//! with one-sided hits and any distance see the same occluders on the same
//! texels, so the only difference is AOV's neglect of occlusion between
//! occluders; at a finite δ the falloff g_P against a hard cut adds to it.

use aobake::bake::{self, Evaluator, MaxDistance, OccluderScope};
use aobake::raytrace::{Backfaces, RayOptions};
use aobake::{BakeConfig, Stage};
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (out, size, rays) = (&args[1], args[2].parse().unwrap(), args[3].parse().unwrap());
    let distance: MaxDistance = args[4].parse().unwrap();
    let mut f = std::io::BufWriter::new(std::fs::File::create(out).unwrap());
    writeln!(f, "model,scope,object,sum,max,truth").unwrap();
    for model in &args[5..] {
        let scene = aobake::scene::load(std::path::Path::new(model)).unwrap();
        for scope in [OccluderScope::Scene, OccluderScope::SelfOnly] {
            let config = BakeConfig {
                size,
                occluders: scope,
                max_distance: distance,
                ..Default::default()
            };
            let all = bake::scene_occluders(&scene);
            let delta = bake::resolve_max_distance(distance, &scene.bounds);
            for o in &scene.objects {
                let inputs = bake::object_inputs(&scene, o, &config, delta, &all, || {}).unwrap();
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
                let rt = bake::raytrace_object(size, &inputs, &opts, delta, &mut on, &|_, _| {});
                for k in 0..aov.covered.len() {
                    if aov.covered[k] && rt.covered[k] {
                        writeln!(
                            f,
                            "{model},{scope:?},{},{},{},{}",
                            o.name, aov.sum[k], aov.max[k], rt.sum[k]
                        )
                        .unwrap();
                    }
                }
            }
            eprintln!("{model} {scope:?} done");
        }
    }
}
