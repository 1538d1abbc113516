//! `aobake preview`: golden images with a tolerance (the actual image and a
//! difference image are written on failure), turntable sheets and errors.

mod common;

use common::{aobake, stderr};
use std::path::{Path, PathBuf};

fn root(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Bakes the bundled Cornell box (CPU backend: deterministic maps) at 64².
fn baked_cornell(dir: &Path) -> PathBuf {
    baked_cornell_with(dir, &[])
}

/// [`baked_cornell`] with `extra` bake options.
fn baked_cornell_with(dir: &Path, extra: &[&str]) -> PathBuf {
    let input = root("assets/cornell-box/cornell-box.glb");
    let mut args = vec!["bake", input.to_str().unwrap(), "-o", dir.to_str().unwrap()];
    args.extend([
        "--backend",
        "cpu",
        "--size",
        "64",
        "--occluders",
        "scene",
        "-q",
    ]);
    args.extend(extra);
    let o = aobake(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    dir.join("cornell-box.baked.glb")
}

/// Compares `actual` with the golden PNG: mean absolute difference ≤ `mean_tol`
/// and 99th percentile ≤ `p99_tol` (channel values in [0, 1]). On failure the
/// actual and a difference image go to target/preview-failures/.
fn assert_matches_golden(actual: &Path, golden: &str, mean_tol: f32, p99_tol: f32) {
    let a = image::open(actual).unwrap().to_rgba8();
    let golden_path = root("tests/golden").join(golden);
    let g = image::open(&golden_path)
        .unwrap_or_else(|e| panic!("{e}: {}", golden_path.display()))
        .to_rgba8();
    assert_eq!(a.dimensions(), g.dimensions(), "image size");
    let mut diffs: Vec<f32> = a
        .pixels()
        .zip(g.pixels())
        .map(|(p, q)| {
            (0..3)
                .map(|c| (p[c] as f32 - q[c] as f32).abs() / 255.0)
                .fold(0.0, f32::max)
        })
        .collect();
    let mean = diffs.iter().sum::<f32>() / diffs.len() as f32;
    diffs.sort_by(f32::total_cmp);
    let p99 = diffs[(diffs.len() as f32 * 0.99) as usize];
    println!("{golden}: mean abs diff {mean:.5}, p99 {p99:.5}");
    if mean > mean_tol || p99 > p99_tol {
        let dir = root("target/preview-failures");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(actual, dir.join(format!("actual-{golden}"))).unwrap();
        let diff = image::RgbaImage::from_fn(a.width(), a.height(), |x, y| {
            let (p, q) = (a.get_pixel(x, y), g.get_pixel(x, y));
            let d = (0..3)
                .map(|c| (p[c] as i32 - q[c] as i32).unsigned_abs())
                .max()
                .unwrap();
            image::Rgba([(d * 4).min(255) as u8, 0, 0, 255])
        });
        diff.save(dir.join(format!("diff-{golden}"))).unwrap();
        panic!(
            "{golden}: mean {mean:.5} (tolerance {mean_tol}), p99 {p99:.5} (tolerance {p99_tol}); actual and diff in {}",
            dir.display()
        );
    }
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn ao_and_lit_previews_match_golden_images() {
    let dir = tempfile::tempdir().unwrap();
    let glb = baked_cornell(dir.path());
    for (view, golden, sheet) in [
        ("ao", "preview-cornell-ao.png", "1"),
        ("lit", "preview-cornell-lit-turntable4.png", "4"),
    ] {
        let out = dir.path().join(golden);
        let o = aobake(&[
            "preview",
            glb.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--view",
            view,
            "--size",
            "160x120",
            "--turntable",
            sheet,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        if std::env::var_os("AOBAKE_BLESS").is_some() {
            std::fs::copy(&out, root("tests/golden").join(golden)).unwrap();
        }
        assert_matches_golden(&out, golden, 0.01, 0.1);
    }
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn the_ao_view_shows_the_map() {
    // The AO view of a baked room must show occlusion (dark texels) and open
    // surfaces; the same model without maps (the input) shows only white.
    let dir = tempfile::tempdir().unwrap();
    let glb = baked_cornell(dir.path());
    let grey = |input: &Path, name: &str| -> Vec<u8> {
        let out = dir.path().join(name);
        let o = aobake(&[
            "preview",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "128x96",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let img = image::open(&out).unwrap().to_rgba8();
        // Model pixels only: not the background colour of the corner.
        let bg = *img.get_pixel(0, 0);
        img.pixels().filter(|&&p| p != bg).map(|p| p[0]).collect()
    };
    let baked = grey(&glb, "baked.png");
    let plain = grey(&root("assets/cornell-box/cornell-box.glb"), "plain.png");
    assert!(plain.iter().all(|&v| v == 255), "no map: all open");
    let dark = baked.iter().filter(|&&v| v < 200).count();
    assert!(
        dark > baked.len() / 50,
        "{dark} of {} pixels occluded",
        baked.len()
    );
    assert!(baked.iter().filter(|&&v| v > 250).count() > baked.len() / 10);
}

#[test]
fn preview_errors_name_the_file_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shot.png");
    let missing = dir.path().join("missing.glb");
    let o = aobake(&[
        "preview",
        missing.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("missing.glb"), "{}", stderr(&o));
    assert!(!out.exists());
    let o = aobake(&["preview", "x.glb", "--size", "10x10"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = aobake(&["preview", "x.glb", "--size", "big"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn the_bent_view_shows_the_bent_normal_map() {
    // With --bent-normals the baked glTF links the map from each material's
    // extras; the bent view shows it: the room's corners bend away from the
    // walls (colours off the flat (128, 128, 255)), and without it all is flat.
    let dir = tempfile::tempdir().unwrap();
    let with = baked_cornell_with(
        &dir.path().join("bent"),
        &["--bent-normals", "--bent-rays", "64"],
    );
    let without = baked_cornell(&dir.path().join("plain"));
    let json = |glb: &Path| {
        let g = gltf::Gltf::open(glb).unwrap();
        g.document.into_json()
    };
    let linked = json(&with)
        .materials
        .iter()
        .filter(|m| {
            m.extras
                .as_ref()
                .is_some_and(|e| e.get().contains("bentNormalTexture"))
        })
        .count();
    assert!(linked > 0, "no material links the bent-normal map");
    let colours = |glb: &Path, name: &str| -> Vec<[u8; 3]> {
        let out = dir.path().join(name);
        let o = aobake(&[
            "preview",
            glb.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--size",
            "128x96",
            "--view",
            "bent",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let img = image::open(&out).unwrap().to_rgba8();
        let bg = *img.get_pixel(0, 0);
        img.pixels()
            .filter(|&&p| p != bg)
            .map(|p| [p[0], p[1], p[2]])
            .collect()
    };
    // The target is sRGB: flat (0.5, 0.5, 1.0) linear is stored as (188, 188, 255).
    let flat = colours(&without, "flat.png");
    assert!(!flat.is_empty());
    let first = flat[0];
    assert!(
        flat.iter().all(|&c| c == first),
        "without a map every pixel is flat"
    );
    let bent = colours(&with, "bent.png");
    let off = bent
        .iter()
        .filter(|c| c.iter().zip(first).any(|(&a, b)| a.abs_diff(b) > 12))
        .count();
    assert!(off > bent.len() / 20, "{off} of {} pixels bent", bent.len());
}
