//! The packs of the unwrap stage: the first unwrap, stopped before it packs
//! at a padding whose rings alone leave the map under its coverage target;
//! the same charts packed again at another padding or density; and the
//! density searches that run two packs at a time.
//!
//! Why a module of its own: uvunwrap's automatic density packs one density
//! at a time (its placement is serial), which on maps of many charts is most
//! of the unwrap; these searches pack two fixed densities at once, one per
//! core, through uvunwrap's `existing_uvs` (no new segmentation or
//! parameterization).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::UnwrapOptions;

/// uvunwrap's unwrap of `inputs` with `options` (automatic density on a
/// `size`² page), its compact vertices ([`chain`]) and the padding it
/// packed at. With `watch` (adaptive padding), the unwrap counts its charts
/// as it finishes them and, at its first packing trial, stops where their
/// padding rings alone would leave less than
/// [`UnwrapOptions::TARGET_COVERAGE`] of the map ([`rings_exceed`]) and the
/// charts are small (at most [`REDO_FACES_PER_CHART`] faces each). The
/// charts are then unwrapped again, packed once at a quarter of the full
/// density on an open page, and packed at 1 texel ([`repack_auto`]), where
/// the adaptive padding goes from a layout that spills off the map.
///
/// Why: uvunwrap's automatic density halves it while nothing fits one
/// page, so at a padding the map cannot hold it tries 25 densities before
/// it spills onto several pages: merged Sponza at 1024² (12,100 charts,
/// 4 texels: 12,100 × 80 ring texels, 92% of the map) spent 1.90 s on
/// them after 0.24 s on its charts. The count is of uvunwrap's reports
/// of finished charts (one each: tested); a count too low only keeps the
/// slow path.
pub(super) fn first_unwrap(
    inputs: &[uvunwrap::MeshInput<'_>],
    options: &uvunwrap::Options,
    size: u32,
    watch: bool,
) -> Result<(uvunwrap::Atlas, Vec<Vec<u32>>, u32), uvunwrap::Error> {
    let compact = |a: &uvunwrap::Atlas| -> Vec<Vec<u32>> {
        a.meshes
            .iter()
            .map(|m| m.vertices.iter().map(|v| v.xref).collect())
            .collect()
    };
    let watch = watch && options.padding > 1;
    let faces: u64 = inputs.iter().map(|m| m.indices.len() as u64 / 3).sum();
    let (charts, hopeless) = (AtomicUsize::new(0), AtomicBool::new(false));
    let first = uvunwrap::generate_with_progress(inputs, options, |p| match p.stage {
        uvunwrap::Stage::Parameterizing => {
            charts.fetch_add(1, Ordering::Relaxed);
            true
        }
        uvunwrap::Stage::Packing if watch => {
            let charts = charts.load(Ordering::Relaxed);
            let doomed = rings_exceed(charts, options.padding, size)
                && charts as u64 * REDO_FACES_PER_CHART >= faces;
            hopeless.store(doomed, Ordering::Relaxed);
            !doomed
        }
        _ => true,
    });
    match first {
        Err(uvunwrap::Error::Cancelled) if hopeless.load(Ordering::Relaxed) => {
            log::info!(
                "{} charts: their {}-texel rings alone fill over {:.0}% of the {size}x{size} map, packed at 1 texel",
                charts.load(Ordering::Relaxed),
                options.padding,
                100.0 * (1.0 - UnwrapOptions::TARGET_COVERAGE)
            );
            let tight = uvunwrap::Options {
                padding: 1,
                ..*options
            };
            let density = full_density(inputs, size).unwrap_or(1.0) / 4.0;
            let open = uvunwrap::Options {
                density: uvunwrap::Density::Fixed {
                    texels_per_unit: density as f32,
                    page_size: None,
                },
                ..tight
            };
            let sketch = uvunwrap::generate(inputs, &open)?;
            let to_compact = compact(&sketch);
            let atlas = repack_auto(&sketch, &to_compact, inputs, &tight, size)?;
            let to_compact = chain(&atlas, &to_compact);
            Ok((atlas, to_compact, 1))
        }
        first => {
            let atlas = first?;
            let to_compact = compact(&atlas);
            Ok((atlas, to_compact, options.padding))
        }
    }
}

/// Faces per chart, at most, for which [`first_unwrap`] stops a doomed
/// pack and unwraps again. Why: the doomed pack's 25 trials cost about
/// 120 µs a chart, and the segmentation and flattening that a second
/// unwrap repeats 3.5–16 µs a face (measured at the first trial, this
/// machine, 2026-12-24, on maps the rings overflow: merged Sponza at
/// 1024² 0.24 s then 1.90 s, at 512² 0.23 then 0.93; dragon-100k at 256²
/// 1.60 then 0.23; the merged engine 0.42 then 0.31; DamagedHelmet
/// 0.05 then 0.08), so the second unwrap pays where a chart has at most
/// 120 / 16 ≈ 8 faces (merged Sponza 5.5; the dragon 54, the engine 41).
const REDO_FACES_PER_CHART: u64 = 8;

/// Whether `charts` charts at `padding` texels leave less than
/// [`UnwrapOptions::TARGET_COVERAGE`] of a `size`² map to cover at any
/// density. A chart of w × h ≥ 1 × 1 texels takes (w + 2p)(h + 2p) with
/// its rings (charts 2p apart), at least its own texels plus (1 + 2p)² − 1.
pub(super) fn rings_exceed(charts: usize, padding: u32, size: u32) -> bool {
    let ring = ((1 + 2 * padding as u64).pow(2) - 1) as f64;
    charts as f64 * ring > (1.0 - UnwrapOptions::TARGET_COVERAGE) * (size as f64).powi(2)
}

/// Packs `atlas`'s charts again with `options` (its islands kept as they
/// are, through uvunwrap's `existing_uvs`): `to_compact[m][v]` is the input
/// vertex of `inputs[m]` that vertex `v` of the atlas's mesh `m` copies.
///
/// The islands go in in texels of the atlas's page, not in its uvs: an
/// automatic density's page is cropped to the rows it uses and its uvs
/// normalised to that width and height, so in uv an island is squeezed
/// by height / width, and uvunwrap scales an existing island uniformly
/// (to its surface area), keeping its shape. Before 2026-12-24 the
/// repacks took the uvs: the textured box's six charts, from a first
/// layout of 256 × 170 texels, were baked with texels 1.51 times longer
/// one way than the other, the Cornell box's left wall 1.24 times.
pub(super) fn repack(
    atlas: &uvunwrap::Atlas,
    to_compact: &[Vec<u32>],
    inputs: &[uvunwrap::MeshInput<'_>],
    options: &uvunwrap::Options,
) -> Result<uvunwrap::Atlas, uvunwrap::Error> {
    let (width, height) = (atlas.width as f32, atlas.height as f32);
    let data: Vec<(Vec<[f32; 3]>, Vec<[f32; 2]>)> = atlas
        .meshes
        .iter()
        .zip(to_compact)
        .zip(inputs)
        .map(|((m, map), input)| {
            (
                map.iter().map(|&v| input.positions[v as usize]).collect(),
                // In texels, each page's charts moved two pages apart, so
                // that no two pages' charts meet and join into one island.
                m.vertices
                    .iter()
                    .map(|v| {
                        let page = v.page.unwrap_or(0) as f32 * 2.0;
                        [(v.uv[0] + page) * width, v.uv[1] * height]
                    })
                    .collect(),
            )
        })
        .collect();
    let meshes: Vec<uvunwrap::MeshInput<'_>> = data
        .iter()
        .zip(&atlas.meshes)
        .map(|((positions, uvs), m)| uvunwrap::MeshInput {
            existing_uvs: Some(uvs),
            ..uvunwrap::MeshInput::new(positions, &m.indices)
        })
        .collect();
    uvunwrap::generate(&meshes, options)
}

/// Rounds of [`shape_search`].
const SHAPE_SEARCH_ROUNDS: u32 = 2;

/// The shape pack of `atlas`'s charts (a one-page row layout covering
/// `covered` of the `size`² map) at the highest density found to fit one
/// page: [`SHAPE_SEARCH_ROUNDS`] rounds of [`trisect`], from a bracket
/// between the row layout's density and that of a fully covered map (the
/// row layout's over √covered). None: neither fit.
///
/// Why: uvunwrap's automatic density packs one density at a time from the
/// row layout's up, to within 0.25%, and its shape placement is serial.
/// On the merged two-cylinder engine at 1024² (2,679 charts) that took
/// 3.2 s of a 4.0 s unwrap for 61.7% coverage; one fixed-density shape
/// pack took 0.43–0.51 s (this machine, 2026-12-24). Two rounds leave the
/// density within (1/√covered)^(1/9) of the highest that fits (4% at 49%
/// covered), and the greedy placement is not monotone in density anyway.
pub(super) fn shape_search(
    atlas: &uvunwrap::Atlas,
    to_compact: &[Vec<u32>],
    inputs: &[uvunwrap::MeshInput<'_>],
    shape: &uvunwrap::Options,
    size: u32,
    covered: f64,
) -> Result<Option<uvunwrap::Atlas>, uvunwrap::Error> {
    let lo = atlas.texels_per_unit as f64;
    let hi = lo / covered.clamp(1e-6, 1.0).sqrt();
    trisect(
        atlas,
        to_compact,
        inputs,
        shape,
        size,
        (lo, hi),
        SHAPE_SEARCH_ROUNDS,
    )
}

/// The densest one-page pack of `atlas`'s charts with `options` (its
/// density replaced by fixed ones on `size`² pages) that `rounds` rounds of
/// trisection find in `(lo, hi)`: each round packs two densities at once
/// (one per core), a third and two thirds of the way (geometrically)
/// through the bracket, and keeps the part that holds the densest fit.
/// None: nothing tried fit one page.
fn trisect(
    atlas: &uvunwrap::Atlas,
    to_compact: &[Vec<u32>],
    inputs: &[uvunwrap::MeshInput<'_>],
    options: &uvunwrap::Options,
    size: u32,
    (mut lo, mut hi): (f64, f64),
    rounds: u32,
) -> Result<Option<uvunwrap::Atlas>, uvunwrap::Error> {
    let at = |s: f64| -> Result<Option<uvunwrap::Atlas>, uvunwrap::Error> {
        let fixed = uvunwrap::Options {
            density: uvunwrap::Density::Fixed {
                texels_per_unit: s as f32,
                page_size: Some(size),
            },
            ..*options
        };
        let next = repack(atlas, to_compact, inputs, &fixed)?;
        Ok((next.page_count == 1).then_some(next))
    };
    let mut best = None;
    for _ in 0..rounds {
        let r = hi / lo;
        if !(r > 1.0 + 1e-3) {
            break;
        }
        let (s1, s2) = (lo * r.powf(1.0 / 3.0), lo * r.powf(2.0 / 3.0));
        let (a, b) = rayon::join(|| at(s1), || at(s2));
        match (a?, b?) {
            (_, Some(b)) => (lo, best) = (s2, Some(b)),
            (Some(a), None) => (lo, hi, best) = (s1, s2, Some(a)),
            (None, None) => hi = s1,
        }
    }
    Ok(best)
}

/// Per output mesh of `next` (a repack of a layout whose vertices copy
/// `prev`'s compact vertices), the compact vertex each of its vertices copies.
pub(super) fn chain(next: &uvunwrap::Atlas, prev: &[Vec<u32>]) -> Vec<Vec<u32>> {
    next.meshes
        .iter()
        .zip(prev)
        .map(|(m, prev)| m.vertices.iter().map(|v| prev[v.xref as usize]).collect())
        .collect()
}

/// Rounds of [`row_search`].
const ROW_SEARCH_ROUNDS: u32 = 4;

/// The charts' row pack at the highest density found to fit one page.
///
/// `rows` (uvunwrap's fast packer at automatic density) packs `atlas`'s
/// charts on one `size`² page at the highest density found in
/// [`ROW_SEARCH_ROUNDS`] rounds of [`trisect`]. The bracket runs from a quarter of the full map's
/// density to that density: the density at which the charts' area alone
/// fills the map (uvunwrap's charts keep their surface area in uv). Four
/// rounds leave it within 4^(1/81), 1.7%. `rows`'s page size is `size`.
/// None: none of the tried densities fit; the caller then falls back to
/// uvunwrap's own search, which also lays out several pages.
///
/// Why: uvunwrap's search packs one density at a time, to within 0.25%. On
/// merged Sponza at 1024² (12,100 charts, padding 1) that took 3.7 s for
/// 58.9% coverage, while one fixed-density row pack took 0.36–0.43 s (this
/// machine, 2026-12-24).
pub(super) fn row_search(
    atlas: &uvunwrap::Atlas,
    to_compact: &[Vec<u32>],
    inputs: &[uvunwrap::MeshInput<'_>],
    rows: &uvunwrap::Options,
    size: u32,
) -> Result<Option<uvunwrap::Atlas>, uvunwrap::Error> {
    let Some(hi) = full_density(inputs, size) else {
        return Ok(None);
    };
    trisect(
        atlas,
        to_compact,
        inputs,
        rows,
        size,
        (hi / 4.0, hi),
        ROW_SEARCH_ROUNDS,
    )
}

/// The density (texels per world unit) at which the surface of `inputs`
/// alone fills a `size`² map: uvunwrap's charts keep their surface area in
/// uv. None where the surface has no area.
pub(super) fn full_density(inputs: &[uvunwrap::MeshInput<'_>], size: u32) -> Option<f64> {
    let area: f64 = inputs
        .iter()
        .flat_map(|m| m.indices.chunks_exact(3).map(move |t| (m.positions, t)))
        .map(|(p, t)| {
            let [a, b, c] = [0, 1, 2].map(|k| glam::DVec3::from(p[t[k] as usize].map(f64::from)));
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    (area > 0.0 && area.is_finite()).then(|| size as f64 / area.sqrt())
}

/// The most triangles per chart for which [`row_search`] replaces
/// uvunwrap's own row-density search. Why: each repack pays once for its
/// mesh (welding, the charts from the existing uvs, the output) and once
/// per trial for its charts (rasterized and placed); the search packs
/// eight times in four rounds of two, where uvunwrap's packs the mesh once
/// and tries several densities. Measured (1024², padding 1, this machine,
/// a probe not kept): uvunwrap's search reported 8 packing trials on
/// merged Sponza (66,453 triangles, 12,100 charts, 5.5 a chart) and on
/// dragon-100k merged three times (300,000 triangles, 5,506 charts, 54 a
/// chart); it took 1.9–2.9 s and 3.25 s, one fixed-density repack
/// 0.23–0.38 s and 0.82–0.87 s. So a trial is about 0.3 s on either (25–62
/// µs a chart) and the mesh's share about 0.5 s on the dragons (1.7 µs a
/// triangle); the search wins where three mesh shares cost less than four
/// trials, below about 20–50 triangles a chart. On the dragons the whole
/// unwrap took 12.1 / 13.5 s with the search against 9.3 / 10.3 s without
/// (two interleaved pairs), and 110 MiB more at the peak.
const ROW_SEARCH_MAX_TRIANGLES_PER_CHART: u64 = 32;

/// Whether [`repack_auto`] searches the row density itself: uvunwrap's
/// fast packer, more than [`UnwrapOptions::SHAPE_SEARCH_MIN_CHARTS`]
/// charts, at most [`ROW_SEARCH_MAX_TRIANGLES_PER_CHART`] triangles a
/// chart on average.
pub(super) fn row_search_applies(packing: uvunwrap::Packing, charts: u32, triangles: u64) -> bool {
    packing == uvunwrap::Packing::Fast
        && charts > UnwrapOptions::SHAPE_SEARCH_MIN_CHARTS
        && triangles <= ROW_SEARCH_MAX_TRIANGLES_PER_CHART * charts as u64
}

/// `atlas`'s charts packed again with `options` at automatic density:
/// through [`row_search`] where the packer is uvunwrap's fast one and the
/// charts are more than [`UnwrapOptions::SHAPE_SEARCH_MIN_CHARTS`] and
/// small (at most [`ROW_SEARCH_MAX_TRIANGLES_PER_CHART`] triangles each on
/// average), else (or where none of its densities fit) through uvunwrap's
/// own search.
pub(super) fn repack_auto(
    atlas: &uvunwrap::Atlas,
    to_compact: &[Vec<u32>],
    inputs: &[uvunwrap::MeshInput<'_>],
    options: &uvunwrap::Options,
    size: u32,
) -> Result<uvunwrap::Atlas, uvunwrap::Error> {
    let triangles: u64 = inputs.iter().map(|m| m.indices.len() as u64 / 3).sum();
    if row_search_applies(options.packing, atlas.chart_count, triangles) {
        if let Some(found) = row_search(atlas, to_compact, inputs, options, size)? {
            return Ok(found);
        }
    }
    repack(atlas, to_compact, inputs, options)
}
