//! How far from square the bake texels are: per object of a model, the
//! area-weighted mean and the largest ratio of the two singular values of
//! each bake triangle's map from its uv (in texels of a `SIZE`² map) to its
//! own plane (1: square texels; 1.5: texels half again as long one way),
//! with the charts and the share of the map they cover, for the default
//! unwrap: `cargo run --release --example texel_stretch -- MODEL SIZE`
//! (`scripts/texel-stretch` runs it over the shared models).
//!
//! Why: see `aobake::stages::gbuffer::texel_stretch`, which it sums.

use aobake::stages::gbuffer::{coverage_stats, texel_stretch};
use aobake::stages::unwrap::{bake_uvs, UvSource};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: texel_stretch MODEL SIZE");
        std::process::exit(2);
    }
    let size: u32 = args[2].parse().expect("SIZE: a number");
    let map = aobake::MapSize::new(size).expect("map size");
    let scene = aobake::stages::load::load(std::path::Path::new(&args[1])).expect("load");
    for o in &scene.objects {
        let uvs = bake_uvs(o, &UvSource::default(), map).expect("unwrap");
        let (mut area, mut weighted, mut worst) = (0.0, 0.0, 1.0f64);
        for (a, s) in uvs.uv_triangles().filter_map(|t| texel_stretch(&t, size)) {
            (area, weighted, worst) = (area + a, weighted + a * s, worst.max(s));
        }
        let n = size as usize;
        let covered = coverage_stats(n, n, uvs.uv_triangles().map(|t| t.uv)).covered;
        println!(
            "{:36} charts {:5}  covered {:5.1}%  stretch mean {:.3} largest {:.2}",
            o.name,
            uvs.charts,
            100.0 * covered as f64 / (n * n) as f64,
            weighted / area.max(f64::MIN_POSITIVE),
            worst
        );
    }
}
