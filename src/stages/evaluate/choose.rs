//! Slices or rays, per tile: the method a sample texel of the tile does
//! less work with.
//!
//! Why: a tile the sum would cost too much in takes slices or rays, which
//! compute the same quantity (the hard cut at δ with binary visibility),
//! so the choice changes the time and the kind of noise, not the answer.
//! The plan chooses by the tile's occluder count alone: slices up to 2,048
//! occluders a texel, rays above. But what a slice costs depends on how
//! many triangles its plane cuts, not on the count. Forced one way or the
//! other over the same tiles (every tile above 64 occluders, 256², δ 10%,
//! scene occluders, this 2-core machine, 2026-12-24), the lantern's
//! evaluate stage took 1.88 s with rays and 4.20 s with slices, and
//! flight-helmet 6.07 against 16.73 s. sample-room took 4.36 against
//! 3.25 s, and suzanne 0.34 against 0.33 s. A texel's work is counted
//! each way ([`Work`]): the slices' triangles offered and plane crossings,
//! the rays' packets and the lane groups their triangles are tested in.
//! The counts are deterministic, so the choice, and the map, are the same
//! on every run. Only the tiles the plan gives slices are chosen again
//! ([`Sampler::tiles`]): where rays cost less, it was there.

use glam::Vec3;
use rayon::prelude::*;

use super::cap::{band_rays, HALVING};
use super::raytrace::Scene;
use super::sampling::{directions_in_band, texel_frame};
use crate::stages::gbuffer::TexelBuffer;
use crate::stages::plan::RayTiles;

/// Counts of the work a texel's evaluation does, where asked for
/// ([`Work`]); `()` counts nothing (and compiles to nothing).
pub(super) trait Tally {
    /// A triangle offered to a texel's slices.
    fn slice_offer(&mut self) {}
    /// `n` planes a triangle crosses.
    fn crossings(&mut self, _n: u32) {}
    /// A packet of rays walked.
    fn packet(&mut self) {}
    /// A triangle offered to a packet's rays `rays` (bit r: ray r).
    fn ray_offer(&mut self, _rays: u32) {}
}

impl Tally for () {}

/// The work of one texel's slices and rays (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Work {
    /// Texels measured.
    pub(super) texels: u64,
    /// Triangles offered to the slices.
    pub(super) slice_offers: u64,
    /// (Triangle, plane) crossings.
    pub(super) crossings: u64,
    /// Packets of rays walked.
    pub(super) packets: u64,
    /// Groups of eight lanes with a live ray, over the triangles offered.
    pub(super) lane_groups: u64,
}

impl std::ops::AddAssign for Work {
    fn add_assign(&mut self, w: Work) {
        self.texels += w.texels;
        self.slice_offers += w.slice_offers;
        self.crossings += w.crossings;
        self.packets += w.packets;
        self.lane_groups += w.lane_groups;
    }
}

impl Tally for Work {
    #[inline(always)]
    fn slice_offer(&mut self) {
        self.slice_offers += 1;
    }
    #[inline(always)]
    fn crossings(&mut self, n: u32) {
        self.crossings += n as u64;
    }
    #[inline(always)]
    fn packet(&mut self) {
        self.packets += 1;
    }
    #[inline(always)]
    fn ray_offer(&mut self, rays: u32) {
        self.lane_groups += rays.to_le_bytes().iter().filter(|&&b| b != 0).count() as u64;
    }
}

/// Microseconds of CPU time per unit of work, fitted by least squares,
/// one method at a time, to per-tile timings: every texel of every tile
/// the sum skips was evaluated both ways, each timed, on ten shared models
/// at 256² (Duck, both bunnies, suzanne, DamagedHelmet, the lantern, both
/// dragons, sample-room and flight-helmet; δ 10%, scene occluders; 18,579
/// tiles; this 2-core machine, 2026-12-24). Over each model's tiles the
/// fitted costs came within 0.75–1.35 of the measured ones, and choosing
/// each tile's cheaper method by them came within 2% of choosing by the
/// timings themselves (the lantern's tiles: 5.69 CPU-s as the plan
/// chooses, 3.74 by the fit, 3.72 at best; sample-room 3.40, 3.07, 3.02;
/// suzanne 1.02, 0.84, 0.83; none worse than the plan's by over 1.5%).
/// A texel's own share (the probes, the frame, the open cap's walk for the
/// rays) is the per-texel term.
const SLICE_TEXEL: f64 = 4.518;
/// See [`SLICE_TEXEL`].
const SLICE_OFFER: f64 = 0.0668;
/// See [`SLICE_TEXEL`].
const CROSSING: f64 = 0.0485;
/// See [`SLICE_TEXEL`].
const RAY_TEXEL: f64 = 6.608;
/// See [`SLICE_TEXEL`].
const PACKET: f64 = 1.1797;
/// See [`SLICE_TEXEL`].
const LANE_GROUP: f64 = 0.0607;

/// How much cheaper the other method must look before a block leaves the
/// plan's choice. Why: two texels say less about their block than all of
/// a tile's texels do about the tile, and where both methods cost about
/// the same the switch gains nothing.
const MARGIN: f64 = 1.2;

impl Work {
    /// The slices' estimated cost, µs of CPU time.
    pub(super) fn slices_cost(&self) -> f64 {
        SLICE_TEXEL * self.texels as f64
            + SLICE_OFFER * self.slice_offers as f64
            + CROSSING * self.crossings as f64
    }

    /// The rays' estimated cost, µs of CPU time.
    pub(super) fn rays_cost(&self) -> f64 {
        RAY_TEXEL * self.texels as f64
            + PACKET * self.packets as f64
            + LANE_GROUP * self.lane_groups as f64
    }
}

/// Texels of a block sampled for its choice: the first this many that
/// [`sliced_tiles`]'s `sample` measures, in row order from the block's
/// middle row.
pub(super) const SAMPLES: usize = 2;

/// Tiles a side of a block that one choice serves. Why: a tile is 8 × 8
/// texels up to 1024² ([`crate::stages::plan::tile_size`]), and measuring
/// two of its texels both ways cost about a tenth of the evaluate stage
/// (dragon-100k at 256², in a first build that chose per tile); a block
/// of 4 × 4 tiles costs a sixteenth of that.
pub(super) const BLOCK: usize = 4;

/// Per tile of a `width` × `height` map cut into `tile`-texel tiles,
/// `per_row` a row (tile 0 or a row of none: an empty result), whether the
/// tiles `planned` marks keep their slices: all but those where the work
/// of up to [`SAMPLES`] texels of their block of [`BLOCK`] × [`BLOCK`]
/// tiles (`sample(k)`: None where texel k cannot be measured, uncovered or
/// in contact; only texels of planned tiles are sampled) costs [`MARGIN`]
/// times less as rays. Tiles `planned` leaves out are false.
pub(super) fn sliced_tiles(
    (width, height): (usize, usize),
    (tile, per_row): (usize, usize),
    tiles: usize,
    planned: impl Fn(usize) -> bool + Sync,
    sample: impl Fn(usize) -> Option<Work> + Sync,
) -> Vec<bool> {
    if tile == 0 || per_row == 0 {
        return Vec::new();
    }
    let rows_of_tiles = tiles.div_ceil(per_row);
    let (blocks_x, blocks_y) = (per_row.div_ceil(BLOCK), rows_of_tiles.div_ceil(BLOCK));
    let side = tile * BLOCK;
    let tile_of = |x: usize, y: usize| (y / tile) * per_row + x / tile;
    // Per block, whether it takes rays.
    let rays: Vec<bool> = (0..blocks_x * blocks_y)
        .into_par_iter()
        .map(|b| {
            let (x0, y0) = ((b % blocks_x) * side, (b / blocks_x) * side);
            let (x1, y1) = ((x0 + side).min(width), (y0 + side).min(height));
            let rows = (y0..y1).len();
            // From the middle row down, then the rows above it.
            let order = (0..rows).map(|i| y0 + (rows / 2 + i) % rows.max(1));
            let mut total = Work::default();
            let mut measured = 0;
            'rows: for y in order {
                for x in x0..x1 {
                    let t = tile_of(x, y);
                    if t >= tiles || !planned(t) {
                        continue;
                    }
                    if let Some(w) = sample(y * width + x) {
                        total += w;
                        measured += 1;
                        if measured == SAMPLES {
                            break 'rows;
                        }
                    }
                }
            }
            measured > 0 && total.rays_cost() * MARGIN <= total.slices_cost()
        })
        .collect();
    (0..tiles)
        .map(|t| {
            let (tx, ty) = (t % per_row, t / per_row);
            let block = (ty / BLOCK) * blocks_x + tx / BLOCK;
            planned(t) && !rays[block]
        })
        .collect()
}

/// What a dense tile's texel is evaluated with, to measure it both ways
/// as [`super::union`] would evaluate it.
pub(super) struct Sampler<'a> {
    /// The scene the rays and slices walk.
    pub(super) scene: &'a Scene,
    /// The texels.
    pub(super) gbuffer: &'a TexelBuffer,
    /// Per texel, negative where it is not covered.
    pub(super) sum: &'a [f32],
    /// The rays' offset along the normal (world units), δ (world units,
    /// infinite: none) and whether back faces block.
    pub(super) ray: (f32, f32, bool),
    /// The ray sets' seed.
    pub(super) seed: u64,
    /// Slices a texel.
    pub(super) planes: u32,
    /// Rays a texel over the whole hemisphere.
    pub(super) rays: u32,
    /// The sets of `rays`, halved ([`super::cap::set_sizes`]), in coherent order.
    pub(super) sets: &'a [Vec<(u32, u32)>],
}

impl Sampler<'_> {
    /// Per tile of `ray_tiles` on a `width` × `height` map, whether slices
    /// evaluate it: of the tiles the plan gives slices, those whose block
    /// [`sliced_tiles`] does not send to rays (false for every tile where
    /// there are no slices). The tiles the plan traces stay traced: by the
    /// fitted costs, slicing some of them would have saved at most 0.6% of
    /// any model's tiles' work (suzanne), none on the dense meshes.
    pub(super) fn tiles(&self, ray_tiles: &RayTiles, (width, height): (usize, usize)) -> Vec<bool> {
        let tiles = ray_tiles.traced.len().max(ray_tiles.sliced.len());
        if self.planes == 0 {
            return vec![false; tiles];
        }
        sliced_tiles(
            (width, height),
            (ray_tiles.tile as usize, ray_tiles.per_row as usize),
            tiles,
            |t| ray_tiles.sliced.get(t).copied().unwrap_or(false),
            |k| self.work(k),
        )
    }

    /// The work texel `k` does with slices and with rays (in the band
    /// under its open cap), None where it takes neither: not covered, no
    /// normal, or in contact with a facing triangle.
    pub(super) fn work(&self, k: usize) -> Option<Work> {
        let (scene, g) = (self.scene, self.gbuffer);
        let (offset, t_max, two_sided) = self.ray;
        let (x, nrm) = (g.position[k], g.normal[k].normalize_or_zero());
        if self.sum[k] < 0.0 || !x.is_finite() || nrm == Vec3::ZERO || scene.is_empty() {
            return None;
        }
        if scene.contact(x + offset * nrm, nrm, offset) {
            return None;
        }
        let (origin, _) = scene.ray_origin_below(x, nrm, offset, two_sided);
        let frame = texel_frame(nrm, self.seed, k as u64);
        let mut work = Work {
            texels: 1,
            ..Work::default()
        };
        let mut spans = Vec::new();
        scene.sliced_tallied(
            origin,
            frame,
            self.planes,
            t_max,
            two_sided,
            &mut spans,
            &mut work,
        );
        let band = match self.sets.len() > 1 {
            true => scene.band_from(origin, nrm, t_max, HALVING, &mut None),
            false => 1.0,
        };
        if band > 0.0 {
            let n = self.rays.max(1);
            let traced = band_rays(n, band, super::wide::PACKET as u32);
            let set = &self.sets[(n / traced).trailing_zeros() as usize];
            let mut dirs = Vec::new();
            directions_in_band(frame, set, band, &mut dirs);
            scene.blocked_count_tallied(origin, &dirs, t_max, two_sided, &mut work);
        }
        Some(work)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane groups are the bytes of the ray mask that hold a ray.
    #[test]
    fn a_ray_offer_counts_its_live_groups() {
        let mut w = Work::default();
        w.ray_offer(0x0000_0001);
        w.ray_offer(0x8000_0100);
        w.ray_offer(0xFFFF_FFFF);
        w.ray_offer(0);
        assert_eq!(w.lane_groups, 1 + 2 + 4);
    }

    /// Each block of tiles is chosen from its own texels: a map of four
    /// blocks (2-texel tiles, blocks of 4 × 4 of them), the first whose
    /// texels do little slice work, the second much; in the first, a tile
    /// the plan does not slice stays false and is never sampled. The third
    /// has nothing to measure and the fourth costs a little more sliced,
    /// within the margin: both keep their slices. The samples start at the
    /// block's middle row.
    #[test]
    fn each_block_takes_the_cheaper_method_of_its_texels() {
        let (w, h, tile) = (32, 8, 2);
        let per_row = w / tile;
        let tiles = per_row * h / tile;
        let sampled = std::sync::Mutex::new(Vec::new());
        let block_of = |k: usize| (k % w) / (tile * BLOCK);
        let chosen = sliced_tiles(
            (w, h),
            (tile, per_row),
            tiles,
            |t| t != 0,
            |k| {
                sampled.lock().unwrap().push(k);
                let work = |offers: u64| Work {
                    texels: 1,
                    slice_offers: offers,
                    crossings: offers,
                    packets: 1,
                    lane_groups: 10,
                };
                match block_of(k) {
                    0 => Some(work(10)),
                    1 => Some(work(1000)),
                    2 => None,
                    // Slices 4.518 + 0.1153·offers = 8.44 against rays 8.39.
                    _ => Some(work(34)),
                }
            },
        );
        assert_eq!(chosen.len(), tiles);
        for t in 0..tiles {
            // Tile 0 is not planned; block 1 takes rays; the rest keep slices.
            let want = t != 0 && (t % per_row) / BLOCK != 1;
            assert_eq!(chosen[t], want, "tile {t}");
        }
        let sampled = sampled.into_inner().unwrap();
        // Block 0's samples: its middle row (y = 4), not tile 0's texels.
        assert!(
            sampled.iter().any(|&k| k / w == 4 && block_of(k) == 0),
            "{sampled:?}"
        );
        assert!(
            !sampled.iter().any(|&k| k % w < tile && k / w < tile),
            "{sampled:?}"
        );
        assert!(
            !sampled.iter().any(|&k| k / w == 0 && block_of(k) < 2),
            "{sampled:?}"
        );
    }
}
