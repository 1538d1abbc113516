//! Writes (sum, largest group sum, ray-traced truth) per covered texel as CSV, for fitting the
//! overlap compensation: `cargo run --release --example overlap_data -- OUT.csv SIZE RAYS DIST MODEL...`
//! (DIST as `--max-distance`: inf, 10%, 0.5). AOV with δ = ∞ and the ray tracer
//! with one-sided hits and any distance see the same occluders on the same
//! texels, so the only difference is AOV's neglect of occlusion between
//! occluders; at a finite δ the falloff g_P against a hard cut adds to it.

use aobake::stages::evaluate::analytic_sums;
use aobake::stages::evaluate::raytrace::{occlusion_fraction, Backfaces, RayOptions};
use aobake::stages::evaluate::TexelGBuffer;
use aobake::stages::gbuffer::rasterize_map;
use aobake::{BakeConfig, Evaluator, MapSize, MaxDistance, OccluderScope};
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (out, size, rays) = (
        &args[1],
        MapSize::new(args[2].parse().unwrap()).unwrap(),
        args[3].parse().unwrap(),
    );
    let distance: MaxDistance = args[4].parse().unwrap();
    let mut f = std::io::BufWriter::new(std::fs::File::create(out).unwrap());
    writeln!(f, "model,scope,object,sum,max,truth").unwrap();
    for model in &args[5..] {
        let scene = aobake::stages::load::load(std::path::Path::new(model)).unwrap();
        for scope in [OccluderScope::Scene, OccluderScope::SelfOnly] {
            let config = BakeConfig {
                size,
                occluders: scope,
                max_distance: distance,
                ..Default::default()
            };
            let prepared =
                aobake::pipeline::SceneBake::new(&scene, &config, &Evaluator::Cpu).unwrap();
            let delta = prepared.delta;
            for o in &scene.objects {
                let inputs = prepared.inputs(o).unwrap();
                let plan = inputs.plan(&config);
                let texels = rasterize_map(size, &inputs.receivers);
                let gbuffer = TexelGBuffer::Cpu(texels.clone());
                let aov = analytic_sums(
                    &Evaluator::Cpu,
                    &gbuffer,
                    &inputs.eval_inputs(&plan),
                    Default::default(),
                    &mut |_| {},
                    &|_, _| {},
                )
                .unwrap();
                let opts = RayOptions {
                    rays,
                    backfaces: Backfaces::Ignore,
                    seed: 1,
                };
                let rt = occlusion_fraction(
                    &texels,
                    &inputs.occluders,
                    &opts,
                    delta,
                    inputs.object_size,
                    &|_, _| {},
                );
                for k in 0..aov.sum.len() {
                    if aov.sum[k] >= 0.0 && rt[k] >= 0.0 {
                        writeln!(
                            f,
                            "{model},{scope:?},{},{},{},{}",
                            o.name, aov.sum[k], aov.max[k], rt[k]
                        )
                        .unwrap();
                    }
                }
            }
            eprintln!("{model} {scope:?} done");
        }
    }
}
