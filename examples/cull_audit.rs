//! Checks on a real model that culling is exact: evaluates every (texel,
//! occluder) pair of the named objects (all when none are named) and prints
//! every pair the tile plan skips although its term is not 0.0 (the CPU
//! backend's per-pair early outs are the reference's own, bit-identical).
//! Costs an exhaustive bake of those objects.
//!
//! `cargo run --release --example cull_audit -- MODEL SIZE [OBJECT...]`

use aobake::{BakeConfig, MapSize};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: cull_audit MODEL SIZE [OBJECT...]");
        std::process::exit(2);
    }
    let path = std::path::Path::new(&args[1]);
    let config = BakeConfig {
        size: MapSize::new(args[2].parse().expect("SIZE: a number")).expect("SIZE: 16..=8192"),
        ..Default::default()
    };
    let names = &args[3..];
    let scene = aobake::stages::load::load(path).expect("load");
    let prepared = aobake::pipeline::SceneBake::new(&scene, &config, &aobake::Evaluator::Cpu)
        .expect("max distance");
    let mut total = 0usize;
    for o in &scene.objects {
        if !names.is_empty() && !names.contains(&o.name) {
            continue;
        }
        let inputs = prepared.inputs(o).expect("inputs");
        let plan = inputs.plan(&config);
        let gbuffer = aobake::stages::gbuffer::rasterize_map(config.size, &inputs.receivers);
        let skipped = aobake::stages::evaluate::analytic::skipped_contributions(
            &gbuffer,
            &inputs.occluders,
            inputs.params,
            &plan,
            aobake::Falloff::HardCut,
        );
        println!(
            "{}: {} skipped pairs with a non-zero term",
            o.name,
            skipped.len()
        );
        for s in &skipped {
            let t = inputs.occluders[s.occluder];
            println!(
                "  texel {} ({}, {}) x {} n {} occluder {} {:?} value {:e}",
                s.texel,
                s.texel % config.size.edge(),
                s.texel / config.size.edge(),
                gbuffer.position[s.texel],
                gbuffer.normal[s.texel],
                s.occluder,
                t,
                s.value,
            );
        }
        total += skipped.len();
    }
    println!("total {total}");
    std::process::exit((total > 0) as i32);
}
