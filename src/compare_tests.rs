//! Tests of [`super`]: statistics, map and mask reading, difference images.

use super::*;
use crate::io::maps::{write_exr, write_png, PngDepth};

/// File names in `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A map of `n` values in `[0, 0.5)`, multiples of 1/128, so that adding
/// 0.125 is exact in `f32`.
fn ramp(n: usize) -> Vec<f32> {
    (0..n).map(|i| (i % 64) as f32 / 128.0).collect()
}

/// The texel at `(x, y)` of an RGB8 PNG.
fn pixel(path: &Path, x: u32, y: u32) -> [u8; 3] {
    let img = image::open(path).unwrap();
    assert_eq!(img.color(), image::ColorType::Rgb8);
    img.into_rgb8().get_pixel(x, y).0
}

#[test]
fn identical_maps_give_exact_zeros() {
    let a = ramp(1000);
    let zero = MapStats {
        texels: 1000,
        rmse: 0.0,
        mean_signed: 0.0,
        p99_abs: 0.0,
        max_abs: 0.0,
    };
    assert_eq!(compare(&a, &a, None).unwrap(), zero);
    let s = compare(&a, &a, Some(&vec![true; 1000])).unwrap();
    assert_eq!(s, zero);
    assert_eq!(s.diff_scale(), MIN_DIFF_SCALE);
}

#[test]
fn constant_offset_is_reported_exactly() {
    const C: f32 = 0.125;
    for n in [1, 7, 100, 1001, 4096] {
        let a = ramp(n);
        let b: Vec<f32> = a.iter().map(|v| v + C).collect();
        let s = compare(&a, &b, None).unwrap();
        let c = f64::from(C);
        assert_eq!(s.texels, n);
        assert_eq!(s.rmse, c, "n = {n}");
        assert_eq!(s.mean_signed, -c, "n = {n}");
        assert_eq!(s.p99_abs, c, "n = {n}");
        assert_eq!(s.max_abs, c, "n = {n}");
        // The other way round only flips the sign of the mean.
        let s = compare(&b, &a, None).unwrap();
        assert_eq!((s.rmse, s.mean_signed, s.p99_abs, s.max_abs), (c, c, c, c));
    }
}

#[test]
fn mask_excludes_texels() {
    let n = 256;
    let a = ramp(n);
    let mut b: Vec<f32> = a.iter().map(|v| v + 0.125).collect();
    let mut mask = vec![true; n];
    for i in (0..n).step_by(3) {
        mask[i] = false;
        b[i] = 1000.0;
    }
    b[1] = f32::NAN; // uncovered texels may hold anything
    mask[1] = false;
    let covered = mask.iter().filter(|&&c| c).count();
    let s = compare(&a, &b, Some(&mask)).unwrap();
    assert_eq!(s.texels, covered);
    assert_eq!(
        (s.rmse, s.mean_signed, s.p99_abs, s.max_abs),
        (0.125, -0.125, 0.125, 0.125)
    );
    // Without the mask the huge difference shows (and the NaN is an error).
    b[1] = a[1];
    let s = compare(&a, &b, None).unwrap();
    assert_eq!(s.texels, n);
    assert!(s.max_abs > 999.0 && s.rmse > 100.0, "{s:?}");
}

#[test]
fn p99_is_nearest_rank() {
    // |A - B| = 1, 2, ..., n (shuffled); the nearest rank is ceil(0.99 n).
    for (n, rank) in [
        (1, 1),
        (50, 50),
        (99, 99),
        (100, 99),
        (101, 100),
        (200, 198),
        (1000, 990),
    ] {
        let a = vec![0.0f32; n];
        let b: Vec<f32> = (0..n).map(|i| ((i * 37) % n + 1) as f32).collect();
        let s = compare(&a, &b, None).unwrap();
        assert_eq!(s.p99_abs, rank as f64, "n = {n}");
        assert_eq!(s.max_abs, n as f64);
        let mean = (n + 1) as f64 / 2.0;
        assert_eq!(s.mean_signed, -mean);
    }
}

#[test]
fn mixed_signs_give_expected_statistics() {
    // Errors -0.5, +0.5, -0.25, +0.25: rmse = sqrt(0.15625), mean 0.
    let a = [0.0, 1.0, 0.25, 0.75];
    let b = [0.5, 0.5, 0.5, 0.5];
    let s = compare(&a, &b, None).unwrap();
    assert_eq!(s.mean_signed, 0.0);
    assert!((s.rmse - 0.15625f64.sqrt()).abs() < 1e-12);
    assert_eq!((s.p99_abs, s.max_abs), (0.5, 0.5));
}

#[test]
fn size_mismatch_names_both_files() {
    let err = check_same_size(
        Path::new("a.exr"),
        (1024, 1024),
        Path::new("b.exr"),
        (512, 512),
    )
    .unwrap_err();
    assert!(matches!(err, CompareError::SizeMismatch { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        "maps differ in size (1024x1024 vs 512x512): a.exr, b.exr"
    );
    let err = check_same_size(Path::new("a.exr"), (4, 2), Path::new("m.png"), (2, 4)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "maps differ in size (4x2 vs 2x4): a.exr, m.png"
    );
    check_same_size(Path::new("a.exr"), (3, 5), Path::new("b.png"), (3, 5)).unwrap();
}

#[test]
fn buffer_length_mismatch_is_an_error() {
    let err = compare(&[0.0; 4], &[0.0; 3], None).unwrap_err();
    assert!(matches!(err, CompareError::Buffers { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        "map buffers do not match (a: 4, b: 3 values)"
    );
    let err = compare(&[0.0; 4], &[0.0; 4], Some(&[true; 5])).unwrap_err();
    assert_eq!(
        err.to_string(),
        "map buffers do not match (a: 4, b: 4, mask: 5 values)"
    );
}

#[test]
fn nothing_covered_is_an_error() {
    let err = compare(&[0.0; 4], &[1.0; 4], Some(&[false; 4])).unwrap_err();
    assert!(matches!(err, CompareError::NothingCovered), "{err:?}");
    assert_eq!(err.to_string(), "no covered texels to compare");
    let err = compare(&[], &[], None).unwrap_err();
    assert!(matches!(err, CompareError::NothingCovered), "{err:?}");
}

#[test]
fn non_finite_covered_texel_is_an_error() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut b = [0.5f32; 6];
        b[4] = bad;
        let err = compare(&[0.5; 6], &b, None).unwrap_err();
        assert!(
            matches!(err, CompareError::NonFinite { texel: 4, .. }),
            "{err:?}"
        );
        assert!(err
            .to_string()
            .starts_with("map value is not finite at texel 4"));
        let err = compare(&b, &[0.5; 6], None).unwrap_err();
        assert!(matches!(err, CompareError::NonFinite { texel: 4, .. }));
    }
}

#[test]
fn read_map_exr_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.ao.exr");
    let (w, h) = (13, 7);
    let values: Vec<f32> = (0..w * h)
        .map(|i| (i as f32 * 0.123_456_79).sin())
        .collect();
    write_exr(&path, &values, w, h).unwrap();
    let (back, bw, bh) = read_map(&path).unwrap();
    assert_eq!((bw, bh), (w, h));
    assert_eq!(back, values);
    // Upper-case extension too.
    let upper = dir.path().join("Y.EXR");
    std::fs::copy(&path, &upper).unwrap();
    assert_eq!(read_map(&upper).unwrap().0, values);
}

#[test]
fn read_map_png_16_bit_round_trip_is_exact_to_one_step() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.ao.png");
    let (w, h) = (17, 9);
    let values: Vec<f32> = (0..w * h)
        .map(|i| (i as f32 * 0.377).fract())
        .chain([0.0, 1.0, 1.0 / 65535.0])
        .take(w * h)
        .collect();
    write_png(&path, &values, w, h, PngDepth::Sixteen).unwrap();
    let (back, bw, bh) = read_map(&path).unwrap();
    assert_eq!((bw, bh), (w, h));
    for (&v, &r) in values.iter().zip(&back) {
        assert!((r - v).abs() <= 0.5 / 65535.0 + 1e-7, "{v} -> {r}");
        // Exactly a quantisation step.
        let q = (r * 65535.0).round();
        assert_eq!(q / 65535.0, r);
    }
    // Exact steps come back exactly.
    let steps: Vec<f32> = (0..w * h).map(|i| (i * 431) as f32 / 65535.0).collect();
    write_png(&path, &steps, w, h, PngDepth::Sixteen).unwrap();
    assert_eq!(read_map(&path).unwrap().0, steps);
}

#[test]
fn read_map_png_8_bit_and_colour_channels() {
    let dir = tempfile::tempdir().unwrap();
    let grey = dir.path().join("g.png");
    write_png(&grey, &[0.0, 0.5, 1.0, 0.25], 2, 2, PngDepth::Eight).unwrap();
    let (v, w, h) = read_map(&grey).unwrap();
    assert_eq!((w, h), (2, 2));
    assert_eq!(v, [0.0, 128.0 / 255.0, 1.0, 64.0 / 255.0]);

    // RGB8: the R channel.
    let rgb = dir.path().join("rgb.png");
    image::RgbImage::from_raw(2, 1, vec![255, 0, 0, 51, 255, 255])
        .unwrap()
        .save(&rgb)
        .unwrap();
    assert_eq!(read_map(&rgb).unwrap(), (vec![1.0, 0.2], 2, 1));

    // RGBA16: the R channel, alpha ignored.
    let rgba = dir.path().join("rgba.png");
    image::ImageBuffer::<image::Rgba<u16>, _>::from_raw(1, 2, vec![65535, 0, 0, 0, 0, 9, 9, 65535])
        .unwrap()
        .save(&rgba)
        .unwrap();
    assert_eq!(read_map(&rgba).unwrap(), (vec![1.0, 0.0], 1, 2));
}

#[test]
fn read_map_errors_end_with_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let tga = dir.path().join("x.tga");
    let err = read_map(&tga).unwrap_err();
    assert!(
        matches!(err, CompareError::UnsupportedFormat { .. }),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        format!(
            "unsupported map format (expected .exr or .png): {}",
            tga.display()
        )
    );
    for name in ["missing.png", "missing.exr"] {
        let path = dir.path().join(name);
        let err = read_map(&path).unwrap_err();
        assert!(err.to_string().ends_with(&*path.to_string_lossy()), "{err}");
    }
    // Not a PNG at all.
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"not a png").unwrap();
    let err = read_map(&junk).unwrap_err();
    assert!(matches!(err, CompareError::ReadPng { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        format!("cannot read png map: {}", junk.display())
    );
}

#[test]
fn mask_round_trip_and_threshold() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.coverage.png");
    let mask = [true, false, false, true, true, false];
    write_mask_png(&path, &mask, 3, 2).unwrap();
    assert_eq!(entries(dir.path()), ["x.coverage.png"]);
    let img = image::open(&path).unwrap();
    assert_eq!(img.color(), image::ColorType::L8);
    assert_eq!(img.into_luma8().into_raw(), [255, 0, 0, 255, 255, 0]);
    assert_eq!(read_mask(&path).unwrap(), (mask.to_vec(), 3, 2));

    // Threshold 0.5: 127 is not covered, 128 is; the R channel of RGB.
    let rgb = dir.path().join("m.png");
    image::RgbImage::from_raw(4, 1, vec![0, 255, 255, 127, 255, 255, 128, 0, 0, 255, 0, 0])
        .unwrap()
        .save(&rgb)
        .unwrap();
    assert_eq!(
        read_mask(&rgb).unwrap(),
        (vec![false, false, true, true], 4, 1)
    );

    let err = write_mask_png(&path, &mask, 2, 2).unwrap_err();
    assert!(matches!(err, CompareError::Buffers { .. }), "{err:?}");
}

#[test]
fn diff_png_colours() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("diff.png");
    // Row 0: equal, A < B by scale, A > B by scale, A > B by 2 scale.
    // Row 1: uncovered, A < B by half the scale, NaN, equal.
    let a = [0.5, 0.25, 0.75, 1.0, 0.0, 0.375, f32::NAN, 0.0];
    let b = [0.5, 0.5, 0.5, 0.5, 1.0, 0.5, 0.5, 0.0];
    let mask = [true, true, true, true, false, true, true, true];
    write_diff_png(&path, &a, &b, Some(&mask), 4, 2, 0.25).unwrap();
    assert_eq!(entries(dir.path()), ["diff.png"]);
    assert_eq!(pixel(&path, 0, 0), [255, 255, 255]);
    assert_eq!(pixel(&path, 1, 0), [0x21, 0x66, 0xac]);
    assert_eq!(pixel(&path, 2, 0), [0xb2, 0x18, 0x2b]);
    assert_eq!(pixel(&path, 3, 0), [0xb2, 0x18, 0x2b]); // saturated
    assert_eq!(pixel(&path, 0, 1), [128, 128, 128]);
    let [r, g, bl] = pixel(&path, 1, 1);
    assert!(bl > r && bl > g && r > 0x21 && r < 255, "{:?}", [r, g, bl]);
    assert_eq!(pixel(&path, 2, 1), [0, 0, 0]);
    assert_eq!(pixel(&path, 3, 1), [255, 255, 255]);

    // No mask: every texel is coloured; overwriting leaves only the file.
    write_diff_png(&path, &a, &b, None, 4, 2, 0.25).unwrap();
    assert_eq!(pixel(&path, 0, 1), [0x21, 0x66, 0xac]);
    assert_eq!(entries(dir.path()), ["diff.png"]);
}

#[test]
fn diff_png_default_scale_saturates_at_max_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.png");
    let a = [0.0, 0.1, 0.2, 0.3];
    let b = [0.0, 0.0, 0.0, 0.0];
    let s = compare(&a, &b, None).unwrap();
    write_diff_png(&path, &a, &b, None, 2, 2, s.diff_scale()).unwrap();
    assert_eq!(pixel(&path, 1, 1), [0xb2, 0x18, 0x2b]);
    assert_ne!(pixel(&path, 0, 1), [0xb2, 0x18, 0x2b]);
    // Identical maps: the minimum scale, all white (and no division by 0).
    write_diff_png(&path, &a, &a, None, 2, 2, 0.0).unwrap();
    for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        assert_eq!(pixel(&path, x, y), [255, 255, 255]);
    }
}

#[test]
fn diff_png_errors_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("diff.png");
    let err = write_diff_png(&path, &[0.0; 4], &[0.0; 4], None, 3, 2, 1.0).unwrap_err();
    assert!(matches!(err, CompareError::Buffers { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        "map buffers do not match (a: 4, b: 4 values for 3x2 texels)"
    );
    let err = write_diff_png(&path, &[0.0; 4], &[0.0; 4], Some(&[true; 3]), 2, 2, 1.0).unwrap_err();
    assert!(matches!(err, CompareError::Buffers { .. }), "{err:?}");
    assert!(write_diff_png(&path, &[], &[], None, 0, 0, 1.0).is_err());
    assert!(entries(dir.path()).is_empty());

    let missing = dir.path().join("no").join("diff.png");
    let err = write_diff_png(&missing, &[0.0; 4], &[0.0; 4], None, 2, 2, 1.0).unwrap_err();
    assert!(matches!(err, CompareError::WritePng { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        format!("cannot write png: {}", missing.display())
    );
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn json_has_the_five_fields() {
    let a = ramp(10);
    let b: Vec<f32> = a.iter().map(|v| v + 0.125).collect();
    let s = compare(&a, &b, None).unwrap();
    let json = serde_json::to_string(&s).unwrap();
    for field in ["texels", "rmse", "mean_signed", "p99_abs", "max_abs"] {
        assert!(json.contains(&format!("\"{field}\":")), "{json}");
    }
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["texels"], 10);
    assert_eq!(v["mean_signed"], -0.125);
    assert_eq!(v.as_object().unwrap().len(), 5);
}

#[test]
fn display_is_one_aligned_line_per_statistic() {
    let s = MapStats {
        texels: 262_144,
        rmse: 0.012_345_6,
        mean_signed: -0.001_234,
        p99_abs: 0.000_012_5,
        max_abs: 0.123_456,
    };
    let text = s.to_string();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5, "{text}");
    assert!(!text.ends_with('\n'));
    assert!(lines.iter().all(|l| l.len() == lines[0].len()), "{text}");
    assert!(lines[0].starts_with("texels") && lines[0].ends_with("262144"));
    assert!(lines[1].starts_with("rmse") && lines[1].ends_with("0.012346"));
    assert!(lines[2].ends_with("-0.001234"), "{text}");
    assert!(lines[3].ends_with("1.250e-5"), "{text}");
    assert!(lines[4].starts_with("max") && lines[4].ends_with("0.123456"));
    let zero = MapStats {
        texels: 1,
        rmse: 0.0,
        mean_signed: 0.0,
        p99_abs: 0.0,
        max_abs: 0.0,
    };
    assert!(zero
        .to_string()
        .lines()
        .nth(2)
        .unwrap()
        .ends_with("+0.000000"));
}
