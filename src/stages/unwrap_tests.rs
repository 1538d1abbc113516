//! Tests of the unwrap stage: adaptive padding, the page spill, shape packing.
use super::*;
use crate::scene::Primitive;

/// `n × n` separate unit quads (every one its own chart), a gap apart.
fn scattered_quads(n: u32) -> Object {
    quad_grid(n, n)
}

/// `cols × rows` separate unit quads, a gap apart.
fn quad_grid(cols: u32, rows: u32) -> Object {
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    for i in 0..cols {
        for j in 0..rows {
            let (x, y) = (2.0 * i as f32, 2.0 * j as f32);
            let base = positions.len() as u32;
            positions.extend([
                Vec3::new(x, y, 0.0),
                Vec3::new(x + 1.0, y, 0.0),
                Vec3::new(x + 1.0, y + 1.0, 0.0),
                Vec3::new(x, y + 1.0, 0.0),
            ]);
            triangles.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
        }
    }
    Object {
        name: "quads".into(),
        mesh_index: 0,
        instances: vec![glam::Mat4::IDENTITY],
        nodes: vec![0],
        primitives: vec![Primitive {
            index: 0,
            positions,
            normals: None,
            tangents: None,
            texcoords: Vec::new(),
            triangles,
        }],
    }
}

/// The first primitive of `object` as uvunwrap's arrays.
fn mesh_arrays(object: &Object) -> (Vec<[f32; 3]>, Vec<u32>) {
    let p = &object.primitives[0];
    let positions = p.positions.iter().map(|v| v.to_array()).collect();
    let indices = p.triangles.iter().flatten().copied().collect();
    (positions, indices)
}

/// uvunwrap's row packer at automatic density on one `size`² page, padding 1.
fn rows_at(size: u32) -> uvunwrap::Options {
    uvunwrap::Options {
        padding: 1,
        density: uvunwrap::Density::Auto { page_size: size },
        packing: uvunwrap::Packing::Fast,
        ..Default::default()
    }
}

/// Per output mesh of `atlas` (a first unwrap), the input vertex each vertex copies.
fn compact_of(atlas: &uvunwrap::Atlas) -> Vec<Vec<u32>> {
    atlas
        .meshes
        .iter()
        .map(|m| m.vertices.iter().map(|v| v.xref).collect())
        .collect()
}

/// The share of the `size`² map that `atlas`'s charts cover.
fn covered_of(a: &uvunwrap::Atlas, size: u32) -> f64 {
    a.utilization as f64 * a.width as f64 * a.height as f64 / (size as f64 * size as f64)
}

fn coverage(object: &Object, opts: UnwrapOptions, size: u32) -> (f64, ObjectUvs) {
    let size = MapSize::new(size).unwrap();
    let uvs = bake_uvs(object, &UvSource::Unwrap(opts), size).unwrap();
    let n = size.edge();
    let stats = coverage_stats(n, n, uvs.uv_triangles().map(|t| t.uv));
    assert_eq!(stats.overlapping, 0, "charts overlap");
    (stats.covered as f64 / (n * n) as f64, uvs)
}

/// Every bake triangle of `uvs` copies vertices of one quad of
/// [`scattered_quads`] `object`, at their positions.
fn assert_copies_its_quad(object: &Object, uvs: &ObjectUvs) {
    let p = &uvs.primitives[0];
    let xref = p.xref.as_ref().unwrap();
    for t in &p.triangles {
        let quads: Vec<u32> = t.iter().map(|&v| xref[v as usize] / 4).collect();
        assert!(quads.iter().all(|&q| q == quads[0]), "{quads:?}");
        for &v in t {
            let original = object.primitives[0].positions[xref[v as usize] as usize];
            assert_eq!(p.positions[v as usize], original);
        }
    }
}

/// The default options with the padding kept at 4 texels, as an explicit
/// `--padding` keeps it.
fn fixed_padding() -> UnwrapOptions {
    UnwrapOptions {
        adaptive_padding: false,
        ..Default::default()
    }
}

/// Many small charts on a small map: 4-texel rings leave little room, so
/// adaptive padding repacks the same charts tighter and covers far more
/// of the map; an explicit padding is kept as given.
#[test]
fn adaptive_padding_repacks_many_small_charts() {
    let object = scattered_quads(16);
    let fixed = fixed_padding();
    let (at_4, _) = coverage(&object, fixed.clone(), 256);
    let (adaptive, uvs) = coverage(&object, UnwrapOptions::default(), 256);
    assert!(at_4 < UnwrapOptions::TARGET_COVERAGE, "{at_4}");
    eprintln!("16² quads at 256²: 4 texels {at_4:.3}, adaptive {adaptive:.3}");
    assert!(
        adaptive >= UnwrapOptions::TARGET_COVERAGE && adaptive > 1.5 * at_4,
        "4 texels: {at_4:.3}, adaptive: {adaptive:.3}"
    );
    // The same charts, and every bake vertex still copies a vertex of its quad.
    assert_eq!(uvs.charts, 16 * 16);
    assert_copies_its_quad(&object, &uvs);
    // A map the charts cover well is left at 4 texels.
    let (big_fixed, _) = coverage(&scattered_quads(3), fixed, 256);
    let (big_adaptive, _) = coverage(&scattered_quads(3), UnwrapOptions::default(), 256);
    assert!(big_fixed >= UnwrapOptions::TARGET_COVERAGE, "{big_fixed}");
    assert_eq!(big_fixed, big_adaptive);
}

/// Charts that spill off one map at 4 texels (16² quads at 64²: each
/// needs 9 × 9 texels with its rings) are repacked onto one, the same
/// charts, each bake vertex still a copy of its own quad's, with either
/// padding rule.
#[test]
fn charts_that_spill_off_the_map_are_repacked_onto_one() {
    let object = scattered_quads(16);
    let fixed = fixed_padding();
    for opts in [fixed, UnwrapOptions::default()] {
        let (cov, uvs) = coverage(&object, opts.clone(), 64);
        assert_eq!(uvs.charts, 16 * 16, "{opts:?}");
        assert!(cov > 0.1, "{opts:?}: {cov}");
        assert_copies_its_quad(&object, &uvs);
    }
}

/// Adaptive padding picks its padding on row layouts, then shape-packs
/// the charts once at that padding: never sparser than the rows alone;
/// above SHAPE_MAX_CHARTS charts the row layout itself is kept.
#[test]
fn adaptive_padding_shape_packs_once_up_to_its_chart_limit() {
    let rows = UnwrapOptions {
        fast_packing: true,
        ..Default::default()
    };
    let object = scattered_quads(16);
    let (rows_cov, _) = coverage(&object, rows.clone(), 256);
    let (shape_cov, _) = coverage(&object, UnwrapOptions::default(), 256);
    assert!(
        shape_cov >= rows_cov,
        "rows {rows_cov:.3}, shape {shape_cov:.3}"
    );
    let many = scattered_quads(65);
    let (_, rows_uvs) = coverage(&many, rows, 512);
    let (_, default_uvs) = coverage(&many, UnwrapOptions::default(), 512);
    assert!(default_uvs.charts > UnwrapOptions::SHAPE_MAX_CHARTS);
    assert_eq!(rows_uvs, default_uvs);
}

/// The two-at-a-time density search ([`shape_search`]) packs organic
/// charts onto one page (the lantern's 125 at 256²: rows 48.2%,
/// uvunwrap's automatic shape pack 55.2%, the search 52.3%), denser than their row layout and within
/// its bound (4% in density, so 8% in coverage) of uvunwrap's own
/// automatic shape pack, and never past a fully covered map.
#[test]
fn the_shape_search_comes_near_the_automatic_pack() {
    // The lantern's lantern (125 charts): organic charts, which shapes
    // pack closer than rows do.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/lantern/lantern.glb");
    let scene = crate::stages::load::load(&path).unwrap();
    let object = scene
        .objects
        .iter()
        .find(|o| o.name == "LanternPole_Lantern")
        .expect("the lantern");
    let (positions, indices) = mesh_arrays(object);
    let inputs = [uvunwrap::MeshInput::new(&positions, &indices)];
    let size = 256;
    let rows = rows_at(size);
    let atlas = uvunwrap::generate(&inputs, &rows).unwrap();
    assert_eq!(atlas.page_count, 1);
    assert!(atlas.chart_count > 100, "{} charts", atlas.chart_count);
    let to_compact = compact_of(&atlas);
    let covered = |a: &uvunwrap::Atlas| covered_of(a, size);
    let shape = uvunwrap::Options {
        packing: uvunwrap::Packing::Shape,
        allow_rotation: false,
        ..rows
    };
    let found = shape_search(&atlas, &to_compact, &inputs, &shape, size, covered(&atlas))
        .unwrap()
        .expect("a density that fits");
    let auto = repack(&atlas, &to_compact, &inputs, &shape).unwrap();
    let (r, f, a) = (covered(&atlas), covered(&found), covered(&auto));
    assert_eq!(found.page_count, 1);
    assert!(f > r, "rows {r:.3}, searched {f:.3}");
    assert!(
        f >= a / 1.09 && f <= 1.0,
        "searched {f:.3}, automatic {a:.3}"
    );
}

/// Above [`UnwrapOptions::SHAPE_SEARCH_MIN_CHARTS`] charts, adaptive
/// padding shape-packs them at the tighter padding straight from the
/// looser layout: one page, no texel claimed twice, every triangle still
/// its own quad's, and at least the row layout's coverage.
#[test]
fn many_charts_are_searched_at_the_tighter_padding() {
    let object = scattered_quads(34);
    let rows = UnwrapOptions {
        fast_packing: true,
        ..Default::default()
    };
    let (rows_cov, rows_uvs) = coverage(&object, rows, 512);
    let (cov, uvs) = coverage(&object, UnwrapOptions::default(), 512);
    assert!(
        uvs.charts > UnwrapOptions::SHAPE_SEARCH_MIN_CHARTS,
        "{} charts",
        uvs.charts
    );
    assert_eq!(rows_uvs.charts, uvs.charts);
    assert_copies_its_quad(&object, &uvs);
    assert!(cov >= rows_cov, "rows {rows_cov:.3}, default {cov:.3}");
}

/// The row search lands near uvunwrap's own row-density search on one page,
/// from a layout that did not fit one (a fixed density overflowing the map),
/// and its layout holds every chart on that page.
#[test]
fn the_row_search_comes_near_the_automatic_row_pack() {
    let object = scattered_quads(34);
    let (positions, indices) = mesh_arrays(&object);
    let inputs = [uvunwrap::MeshInput::new(&positions, &indices)];
    let size = 256;
    let rows = rows_at(size);
    // Twice the density at which the quads' area alone fills the map.
    let spilled = uvunwrap::Options {
        density: uvunwrap::Density::Fixed {
            texels_per_unit: 2.0 * size as f32 / 34.0,
            page_size: Some(size),
        },
        ..rows
    };
    let atlas = uvunwrap::generate(&inputs, &spilled).unwrap();
    assert!(atlas.page_count > 1, "{} pages", atlas.page_count);
    assert!(atlas.chart_count > UnwrapOptions::SHAPE_SEARCH_MIN_CHARTS);
    let to_compact = compact_of(&atlas);
    let covered = |a: &uvunwrap::Atlas| covered_of(a, size);
    let found = search::row_search(&atlas, &to_compact, &inputs, &rows, size)
        .unwrap()
        .expect("a density that fits");
    let auto = repack(&atlas, &to_compact, &inputs, &rows).unwrap();
    assert_eq!((found.page_count, auto.page_count), (1, 1));
    assert_eq!(found.chart_count, atlas.chart_count);
    let (f, a) = (covered(&found), covered(&auto));
    assert!(
        f >= a / 1.04 && f <= 1.0,
        "searched {f:.3}, uvunwrap {a:.3}"
    );
    // Through repack_auto too, which the unwrap calls.
    let via = repack_auto(&atlas, &to_compact, &inputs, &rows, size).unwrap();
    assert_eq!(covered(&via), f);
}

/// The row search replaces uvunwrap's only for many small charts with the
/// fast packer: merged Sponza's (66,453 triangles, 12,100 charts) but not
/// dragon-100k merged three times (300,000 triangles, 5,506 charts), nor
/// 1,024 charts or fewer, nor the shape packer.
#[test]
fn the_row_search_is_for_many_small_charts() {
    use uvunwrap::Packing::{Fast, Shape};
    assert!(search::row_search_applies(Fast, 12_100, 66_453));
    assert!(!search::row_search_applies(Fast, 5_506, 300_000));
    assert!(!search::row_search_applies(Fast, 1_024, 2_048));
    assert!(search::row_search_applies(Fast, 1_025, 2_048));
    assert!(!search::row_search_applies(Shape, 12_100, 66_453));
}

/// The largest [`crate::stages::gbuffer::texel_stretch`] of `uvs` on a
/// `size`² map (1: square texels).
fn worst_anisotropy(uvs: &ObjectUvs, size: u32) -> f64 {
    uvs.uv_triangles()
        .filter_map(|t| crate::stages::gbuffer::texel_stretch(&t, size))
        .fold(1.0, |worst, (_, s)| worst.max(s))
}

/// Repacked charts keep their shape: six unit quads, whose first row
/// layout fills the map's width in fewer rows than it has columns (its
/// page cropped to them, its uvs normalised to both), are baked with
/// square texels by the default unwrap (which shape-packs them again),
/// by adaptive padding's row repack, and at a fixed padding.
#[test]
fn repacked_charts_keep_square_texels() {
    let object = quad_grid(3, 2);
    for opts in [
        UnwrapOptions::default(),
        UnwrapOptions {
            fast_packing: true,
            ..Default::default()
        },
        fixed_padding(),
    ] {
        let (_, uvs) = coverage(&object, opts.clone(), 256);
        let worst = worst_anisotropy(&uvs, 256);
        assert!(
            worst < 1.001,
            "{opts:?}: texels {worst:.4} times longer one way"
        );
    }
}

/// uvunwrap reports each chart it finishes once (what
/// [`search::first_unwrap`] counts): on separate quads and on the
/// lantern's organic charts, the reports are the atlas's chart count.
#[test]
fn the_parameterizing_reports_count_the_charts() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/lantern/lantern.glb");
    let scene = crate::stages::load::load(&path).unwrap();
    let mut objects: Vec<Object> = scene.objects;
    objects.push(scattered_quads(12));
    for object in &objects {
        let (positions, indices) = mesh_arrays(object);
        let inputs = [uvunwrap::MeshInput::new(&positions, &indices)];
        let reports = std::sync::atomic::AtomicUsize::new(0);
        let atlas = uvunwrap::generate_with_progress(&inputs, &rows_at(256), |p| {
            if p.stage == uvunwrap::Stage::Parameterizing {
                reports.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            true
        })
        .unwrap();
        assert!(atlas.chart_count > 1, "{}", object.name);
        assert_eq!(
            reports.into_inner(),
            atlas.chart_count as usize,
            "{}",
            object.name
        );
    }
}

/// The rings' bound: a chart takes at least (1 + 2p)² − 1 texels besides
/// its own, so at 4 texels 80 a chart.
#[test]
fn the_rings_bound_counts_80_texels_a_chart_at_4() {
    // 0.5 · 64² = 2048 texels for rings: 25 charts at 4 texels fit, 26 not.
    assert!(!search::rings_exceed(25, 4, 64));
    assert!(search::rings_exceed(26, 4, 64));
    // At 1 texel 8 a chart: 256 fit.
    assert!(!search::rings_exceed(256, 1, 64));
    assert!(search::rings_exceed(257, 1, 64));
}

/// Many small charts whose 4-texel rings alone overflow half the map (16²
/// quads at 64²: 256 × 80 ring texels against 2,048) are packed straight
/// at 1 texel, with no pack at 4: one page, every chart, as dense as the
/// 4-texel pack's spill repacked at 1 texel (the path it replaces), and
/// the same layout twice. Large charts (the quads split into 32 faces
/// each: more than 8 a chart) keep the first pack.
#[test]
fn a_padding_whose_rings_overflow_the_map_is_skipped() {
    let object = scattered_quads(16);
    let (positions, indices) = mesh_arrays(&object);
    let inputs = [uvunwrap::MeshInput::new(&positions, &indices)];
    let size = 64;
    let options = uvunwrap::Options {
        padding: 4,
        ..rows_at(size)
    };
    let (atlas, to_compact, padding) = search::first_unwrap(&inputs, &options, size, true).unwrap();
    assert_eq!((padding, atlas.page_count, atlas.chart_count), (1, 1, 256));
    assert_eq!(to_compact[0].len(), atlas.meshes[0].vertices.len());
    let again = search::first_unwrap(&inputs, &options, size, true).unwrap();
    assert_eq!(again.0, atlas);
    // The path it replaces: the pack at 4 spills, repacked at 1.
    let (spilled, spilled_compact, kept) =
        search::first_unwrap(&inputs, &options, size, false).unwrap();
    assert_eq!(kept, 4);
    assert!(spilled.page_count > 1, "{} pages", spilled.page_count);
    let tight = uvunwrap::Options {
        padding: 1,
        ..options
    };
    let repacked = repack_auto(&spilled, &spilled_compact, &inputs, &tight, size).unwrap();
    let (new, old) = (covered_of(&atlas, size), covered_of(&repacked, size));
    eprintln!("16² quads at 64²: straight at 1 texel {new:.3}, spilled then repacked {old:.3}");
    assert!(new >= 0.95 * old, "straight {new:.3}, repacked {old:.3}");
    // Quads of 32 faces each: the first pack runs (and spills) as before.
    let fine = fine_quads(16, 4);
    let (positions, indices) = mesh_arrays(&fine);
    let inputs = [uvunwrap::MeshInput::new(&positions, &indices)];
    let (atlas, _, padding) = search::first_unwrap(&inputs, &options, size, true).unwrap();
    assert_eq!(padding, 4);
    assert!(atlas.page_count > 1, "{} pages", atlas.page_count);
}

/// `n × n` separate unit quads, each split into `k × k` cells of two faces.
fn fine_quads(n: u32, k: u32) -> Object {
    let mut object = scattered_quads(n);
    let p = &mut object.primitives[0];
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    for quad in p.positions.chunks(4) {
        let (o, du, dv) = (quad[0], quad[1] - quad[0], quad[3] - quad[0]);
        let base = positions.len() as u32;
        for j in 0..=k {
            for i in 0..=k {
                positions.push(o + du * (i as f32 / k as f32) + dv * (j as f32 / k as f32));
            }
        }
        let at = |i: u32, j: u32| base + j * (k + 1) + i;
        for j in 0..k {
            for i in 0..k {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
    }
    (p.positions, p.triangles) = (positions, triangles);
    object
}
