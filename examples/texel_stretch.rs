//! How far from square the bake texels are: per object of a model, the
//! area-weighted mean and the largest ratio of the two singular values of
//! each bake triangle's map from its uv (in texels of a `SIZE`² map) to its
//! own plane (1: square texels; 1.5: texels half again as long one way),
//! with the charts and the share of the map they cover, for the default
//! unwrap: `cargo run --release --example texel_stretch -- MODEL SIZE`
//! (`scripts/texel-stretch` runs it over the shared models).
//!
//! Why: the unwrap repacks charts as islands that uvunwrap scales
//! uniformly, so anything that squeezes an island before a repack reaches
//! the baked map as stretched texels, and coverage alone does not show it.

use aobake::stages::gbuffer::coverage_stats;
use aobake::stages::unwrap::{bake_uvs, UvSource};
use glam::{DMat2, DVec2};

/// σ₁/σ₂ of the map from a triangle's uv texels to its own plane (None: degenerate).
fn stretch(uv: [glam::Vec2; 3], world: [glam::Vec3; 3], size: f64) -> Option<(f64, f64)> {
    let [e1, e2] = [1, 2].map(|k| (world[k] - world[0]).as_dvec3());
    let n = e1.cross(e2);
    let x = e1.try_normalize()?;
    let y = n.try_normalize()?.cross(x);
    let plane = DMat2::from_cols(
        DVec2::new(e1.dot(x), e1.dot(y)),
        DVec2::new(e2.dot(x), e2.dot(y)),
    );
    let [d1, d2] = [1, 2].map(|k| (uv[k] - uv[0]).as_dvec2() * size);
    let texels = DMat2::from_cols(d1, d2);
    if texels.determinant().abs() < 1e-12 {
        return None;
    }
    let j = plane * texels.inverse();
    let m = j.transpose() * j;
    let (half, det) = (0.5 * (m.x_axis.x + m.y_axis.y), m.determinant());
    let root = (half * half - det).max(0.0).sqrt();
    Some((
        0.5 * n.length(),
        ((half + root) / (half - root).max(1e-30)).sqrt(),
    ))
}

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
        for (a, s) in uvs
            .uv_triangles()
            .filter_map(|t| stretch(t.uv, t.world, size as f64))
        {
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
