//! Times the unwrap stage alone (uvunwrap: charts, parameterisation, packing)
//! for every object of a model, with the default shape packer and with
//! `--fast-pack`'s row packer, and prints charts and map coverage:
//! `cargo run --release --example unwrap_times -- MODEL SIZE`.

use aobake::stages::gbuffer::coverage_stats;
use aobake::stages::unwrap::{bake_uvs, UnwrapOptions, UvSource};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: unwrap_times MODEL SIZE");
        std::process::exit(2);
    }
    let path = std::path::Path::new(&args[1]);
    let size: u32 = args[2].parse().expect("SIZE: a number");
    let scene = aobake::stages::load::load(path).expect("load");
    let triangles: usize = scene.objects.iter().map(|o| o.triangle_count()).sum();
    for fast in [false, true] {
        let source = UvSource::Unwrap(UnwrapOptions {
            fast_packing: fast,
            ..Default::default()
        });
        let (mut charts, mut covered, mut texels, mut secs) = (0u64, 0f64, 0f64, 0f64);
        for o in &scene.objects {
            let start = Instant::now();
            let uvs = bake_uvs(o, &source, aobake::MapSize::new(size).expect("map size"))
                .expect("unwrap");
            secs += start.elapsed().as_secs_f64();
            charts += uvs.charts as u64;
            let stats = coverage_stats(
                size as usize,
                size as usize,
                uvs.uv_triangles().map(|t| t.uv),
            );
            covered += stats.covered as f64;
            texels += (size as f64) * (size as f64);
        }
        println!(
            "{} {size}² {} packer: {triangles} triangles, {} objects, {charts} charts, unwrap {:.2} s, coverage {:.1}%",
            path.display(),
            if fast { "fast (row)" } else { "default (shape)" },
            scene.objects.len(),
            secs,
            100.0 * covered / texels
        );
    }
}
