//! `--high`: a generated plane-plus-box high-poly model and, as the low-poly
//! model, the plane alone in the same UVs. Baked from the high model, the
//! low plane's map must equal the high model's own plane map (the plane
//! baked with the box as a scene occluder) away from the contact; without
//! `--high` the lone plane is open everywhere, so the test fails if the
//! transfer or the occluders are not the high model's. A low plane wider than
//! the high one finds no surface along its border: those texels are reported,
//! warned about and padded, not left black.

mod common;

use std::path::Path;

use common::{read_map_exr, stderr, write_gltf_with_uvs, UvMeshSpec};

const SIZE: usize = 64;

/// The plane z = 0 over x, y ∈ [−w, 1] × [−1, 1], facing +z, with uv = ((x + 1)/2, (1 − y)/2).
fn plane(w: f32) -> UvMeshSpec {
    let p = |x: f32, y: f32| [x, y, 0.0];
    let uv = |x: f32, y: f32| [(x + 1.0) / 2.0, (1.0 - y) / 2.0];
    UvMeshSpec {
        name: "plane",
        positions: vec![p(-w, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-w, 1.0)],
        uvs: vec![uv(-w, -1.0), uv(1.0, -1.0), uv(1.0, 1.0), uv(-w, 1.0)],
        indices: vec![0, 1, 2, 0, 2, 3],
    }
}

/// A closed box standing on the plane, |x|, |y| ≤ 0.25, 0 ≤ z ≤ 0.5, faces
/// outward, each face in its own cell of a 3 × 2 UV grid.
fn stand() -> UvMeshSpec {
    let (lo, hi) = ([-0.25f32, -0.25, 0.0], [0.25f32, 0.25, 0.5]);
    let c = |i: usize, bit: usize| if bit == 0 { lo[i] } else { hi[i] };
    // Each face: the corners in counter-clockwise order seen from outside.
    let faces: [[[usize; 3]; 4]; 6] = [
        [[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]], // bottom (−z)
        [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], // top (+z)
        [[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], // −y
        [[0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]], // +y
        [[0, 0, 0], [0, 0, 1], [0, 1, 1], [0, 1, 0]], // −x
        [[1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]], // +x
    ];
    let mut m = UvMeshSpec {
        name: "stand",
        positions: Vec::new(),
        uvs: Vec::new(),
        indices: Vec::new(),
    };
    for (f, face) in faces.iter().enumerate() {
        let base = m.positions.len() as u32;
        let (cu, cv) = ((f % 3) as f32 / 3.0, (f / 3) as f32 / 2.0);
        for (k, corner) in face.iter().enumerate() {
            m.positions
                .push([c(0, corner[0]), c(1, corner[1]), c(2, corner[2])]);
            let (du, dv) = [(0.05, 0.05), (0.28, 0.05), (0.28, 0.45), (0.05, 0.45)][k];
            m.uvs.push([cu + du, cv + dv]);
        }
        m.indices
            .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    m
}

fn bake(input: &Path, out: &Path, extra: &[&str]) -> String {
    let size = SIZE.to_string();
    let mut args = vec!["--size", &size, "--texcoord", "0", "--max-distance", "0.5"];
    args.extend(extra);
    let o = common::bake_cpu(input, out, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    stderr(&o)
}

/// The world (x, y) of texel k of the plane's UVs.
fn world(k: usize) -> (f32, f32) {
    let (i, j) = (k % SIZE, k / SIZE);
    let (u, v) = (
        (i as f32 + 0.5) / SIZE as f32,
        (j as f32 + 0.5) / SIZE as f32,
    );
    (2.0 * u - 1.0, 1.0 - 2.0 * v)
}

#[test]
fn the_low_plane_baked_from_the_high_model_matches_the_high_plane() {
    let dir = tempfile::tempdir().unwrap();
    let (high, low) = (dir.path().join("high.gltf"), dir.path().join("low.gltf"));
    write_gltf_with_uvs(&high, &[plane(1.0), stand()]);
    write_gltf_with_uvs(&low, &[plane(1.0)]);
    bake(&high, &dir.path().join("own"), &["--occluders", "scene"]);
    let report = dir.path().join("report.json");
    let s = bake(
        &low,
        &dir.path().join("h2l"),
        &[
            "--high",
            high.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
    );
    assert!(s.contains("high-to-low from"), "{s}");
    bake(&low, &dir.path().join("alone"), &[]);
    let own = read_map_exr(&dir.path().join("own/plane.ao.exr"));
    let h2l = read_map_exr(&dir.path().join("h2l/plane.ao.exr"));
    let alone = read_map_exr(&dir.path().join("alone/plane.ao.exr"));
    // Away from the contact: more than two texels (1/16 of a unit) outside the footprint.
    let away: Vec<usize> = (0..SIZE * SIZE)
        .filter(|&k| {
            let (x, y) = world(k);
            x.abs().max(y.abs()) > 0.25 + 2.0 / 32.0
        })
        .collect();
    let (mut worst, mut sum) = (0.0f32, 0.0f64);
    for &k in &away {
        let d = (own[k] - h2l[k]).abs();
        worst = worst.max(d);
        sum += d as f64;
    }
    let mean = sum / away.len() as f64;
    eprintln!(
        "{} texels away from the contact: max |Δ| {worst:.2e}, mean {mean:.2e}",
        away.len()
    );
    assert!(worst <= 2e-3 && mean <= 1e-4, "max {worst}, mean {mean}");
    // The box does occlude the plane around it, and only through --high.
    let shaded = away.iter().filter(|&&k| own[k] < 0.9).count();
    assert!(shaded > 100, "{shaded} texels occluded by the box");
    assert!(alone.iter().all(|&a| a > 0.999), "the lone plane is open");
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let h = &r["files"][0]["objects"][0]["high_to_low"];
    assert_eq!(h["texels_missed"], 0, "{h}");
    assert!(h["cage_world"].as_f64().unwrap() > 0.0);
}

#[test]
fn texels_beyond_the_high_surface_are_reported_and_padded() {
    let dir = tempfile::tempdir().unwrap();
    let (high, low) = (dir.path().join("high.gltf"), dir.path().join("low.gltf"));
    write_gltf_with_uvs(&high, &[plane(1.0), stand()]);
    // The low plane reaches 0.1 further, to x = −1.1, where the high one has no surface.
    let mut wide = plane(1.1);
    wide.uvs = vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    write_gltf_with_uvs(&low, &[wide]);
    let report = dir.path().join("report.json");
    let s = bake(
        &low,
        &dir.path().join("h2l"),
        &[
            "--high",
            high.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
    );
    assert!(
        s.contains("found no high-poly surface within the cage"),
        "{s}"
    );
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let missed = r["files"][0]["objects"][0]["high_to_low"]["texels_missed"]
        .as_u64()
        .unwrap();
    // The strip is 0.1 / 2.1 of the plane's width: about 64 · 3 columns of 64.
    assert!((100..=300).contains(&missed), "{missed} texels missed");
    // The strip x < −1 (u < 0.1 / 2.1, the first three columns): uncovered
    // in the coverage mask, padded from the open plane beside it.
    let map = read_map_exr(&dir.path().join("h2l/plane.ao.exr"));
    let mask = image::open(dir.path().join("h2l/plane.coverage.png"))
        .unwrap()
        .to_luma8();
    for j in 0..SIZE {
        for i in 0..2 {
            assert_eq!(
                mask.get_pixel(i as u32, j as u32).0[0],
                0,
                "texel {i},{j} covered"
            );
            let a = map[j * SIZE + i];
            assert!(a > 0.9, "missed texel {i},{j} holds {a}");
        }
    }
}

#[test]
fn high_to_low_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let low = dir.path().join("low.gltf");
    write_gltf_with_uvs(&low, &[plane(1.0)]);
    let missing = dir.path().join("missing-high.glb");
    let o = common::bake_cpu(
        &low,
        &dir.path().join("out"),
        &["--high", missing.to_str().unwrap()],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing-high.glb"), "{}", stderr(&o));
    assert!(!dir.path().join("out").join("plane.ao.exr").exists());
    let o = common::aobake(&["bake", low.to_str().unwrap(), "--cage-distance", "2%"]);
    assert!(!o.status.success(), "--cage-distance needs --high");
}
