//! Prints, without evaluating anything, how many (covered texel, occluder) pairs a
//! bake evaluates with tile culling and how many the exhaustive method would:
//! `cargo run --release --example pair_counts -- MODEL SIZE`.

use aobake::{BakeConfig, MapSize};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::Path::new(&args[1]);
    let config = BakeConfig {
        size: MapSize::new(args[2].parse().unwrap()).unwrap(),
        ..Default::default()
    };
    let scene = aobake::stages::load::load(path).unwrap();
    let prepared =
        aobake::pipeline::SceneBake::new(&scene, &config, &aobake::Evaluator::Cpu).unwrap();
    let (mut culled, mut exhaustive) = (0u64, 0u64);
    for o in &scene.objects {
        let inputs = prepared.inputs(o).unwrap();
        let plan = inputs.plan(&config);
        culled += plan.texel_pairs();
        let covered: u64 = plan.covered_per_tile.iter().map(|&c| c as u64).sum();
        exhaustive += covered * inputs.occluders.len() as u64;
    }
    println!(
        "{} {} culled {culled} exhaustive {exhaustive} share {:.2}%",
        args[1],
        args[2],
        100.0 * culled as f64 / exhaustive as f64
    );
}
