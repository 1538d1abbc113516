//! Push-pull padding of baked maps (Grossman & Dally 1998).
//!
//! A baked accessibility map only has meaningful values on texels that some
//! triangle covers. Bilinear filtering and mipmapping on the GPU read the
//! texels around each UV island too, so empty texels that keep the clear value
//! show up as dark or bright seams along chart borders. This stage fills every
//! empty texel with a smooth extrapolation of the covered ones, and leaves the
//! covered texels exactly as baked. It runs on the CPU, after the read back.
//!
//! The algorithm is the pull-push of Grossman & Dally, "Point Sample
//! Rendering" (1998), with a 2x2 box filter for the pull and a bilinear
//! prolongation for the push:
//!
//! * Level 0 holds the baked values `c_0` and the weights `w_0` (1 for a
//!   covered texel, 0 otherwise).
//! * Pull, fine to coarse: level `l + 1` is `ceil(w / 2) x ceil(h / 2)`; each
//!   coarse texel `q` gathers its 2x2 children (a child past the border of an
//!   odd-sized level has weight 0): `W = sum w_l`, `c_{l+1}(q) = sum w_l c_l / W`
//!   when `W > 0`, and `w_{l+1}(q) = min(1, W)`. The pull stops at 1x1.
//! * Push, coarse to fine: `c'_L = c_L` and
//!   `c'_l(p) = w_l(p) c_l(p) + (1 - w_l(p)) up(c'_{l+1})(p)`, where `up` is
//!   the bilinear interpolation of the coarser level at the centre of `p`.
//!
//! With a box filter and 0/1 input weights every weight of the pyramid is 0
//! or 1 (`min(1, W)` of a sum of 0s and 1s), so the weights are stored as
//! `bool` and the push reduces to "keep the texel if its weight is 1, else
//! take the interpolated coarser value". Sums are accumulated in `f64`, which
//! makes a constant image stay exactly constant.

/// Options of the padding stage: how the gutter (uncovered texels) is filled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Padding {
    /// Push-pull from the covered texels (the default).
    #[default]
    PushPull,
    /// Leave the gutter as the evaluate stage gave it (1.0, open).
    Off,
}

/// The padding stage: fills `map`'s uncovered texels as `padding` says.
pub fn pad(map: &mut crate::map::AoMap, padding: Padding) {
    match padding {
        Padding::PushPull => {
            let n = map.size.edge();
            push_pull(&mut map.texels, &map.covered, n, n);
        }
        Padding::Off => {}
    }
}

/// The value given to every texel of a map in which no texel is covered:
/// 1.0, fully open accessibility (no occlusion), the neutral value for a
/// glTF occlusion texture.
pub const EMPTY_MAP_VALUE: f32 = 1.0;

/// Fills every texel with `covered[i] == false` by push-pull; covered texels
/// are left bit-for-bit unchanged (they are never written).
///
/// `values` and `covered` are row-major, `width x height`, row 0 first. The
/// filled values are convex combinations of the covered ones, so they lie
/// within their range; covered values should be finite, since a NaN would
/// spread into the texels filled from it. Any size works, odd and non-square
/// included, as does a width or height of 1. If no texel is covered, every
/// texel is set to [`EMPTY_MAP_VALUE`] (1.0, fully open); if all are covered,
/// nothing changes. A width or height of 0 does nothing.
///
/// Single-threaded; memory beyond the inputs is about a third of a texel's
/// `f32` and `bool` for the coarse levels together, with no per-texel
/// allocation.
///
/// # Panics
///
/// If `values.len()` or `covered.len()` is not `width * height`.
pub fn push_pull(values: &mut [f32], covered: &[bool], width: usize, height: usize) {
    let texels = width
        .checked_mul(height)
        .expect("push_pull: width * height overflows usize");
    assert_eq!(
        values.len(),
        texels,
        "push_pull: values.len() must be width * height"
    );
    assert_eq!(
        covered.len(),
        texels,
        "push_pull: covered.len() must be width * height"
    );
    if texels == 0 {
        return;
    }
    let covered_count = covered.iter().filter(|&&c| c).count();
    if covered_count == texels {
        return;
    }
    if covered_count == 0 {
        values.fill(EMPTY_MAP_VALUE);
        return;
    }

    // Pull: build the coarse levels 1..=L, down to 1x1.
    let mut levels: Vec<Level> = Vec::new();
    let (mut w, mut h) = (width, height);
    while w > 1 || h > 1 {
        let next = match levels.last() {
            None => Level::pull(values, covered, w, h),
            Some(finer) => Level::pull(&finer.values, &finer.covered, w, h),
        };
        w = next.width;
        h = next.height;
        levels.push(next);
    }

    // Push: the coarsest level is complete (something is covered), so each
    // finer level becomes complete in turn.
    for l in (1..levels.len()).rev() {
        let (finer, coarser) = levels.split_at_mut(l);
        let fine = &mut finer[l - 1];
        push(
            &mut fine.values,
            &fine.covered,
            fine.width,
            fine.height,
            &coarser[0],
        );
    }
    push(values, covered, width, height, &levels[0]);
}

/// One coarse level of the pyramid: averaged values and 0/1 weights.
struct Level {
    width: usize,
    height: usize,
    values: Vec<f32>,
    covered: Vec<bool>,
}

impl Level {
    /// Box-filters a `width x height` level into a `ceil(width / 2) x
    /// ceil(height / 2)` one; children past the border have weight 0.
    fn pull(values: &[f32], covered: &[bool], width: usize, height: usize) -> Self {
        let cw = width.div_ceil(2);
        let ch = height.div_ceil(2);
        let mut out_values = vec![0.0f32; cw * ch];
        let mut out_covered = vec![false; cw * ch];
        for cy in 0..ch {
            let y0 = 2 * cy;
            let rows: &[usize] = if y0 + 1 < height {
                &[y0, y0 + 1]
            } else {
                &[y0]
            };
            for cx in 0..cw {
                let x0 = 2 * cx;
                let x_end = (x0 + 2).min(width);
                let mut sum = 0.0f64;
                let mut count = 0u32;
                for &y in rows {
                    let row = y * width;
                    for x in x0..x_end {
                        // Never read an uncovered value: it may be NaN.
                        if covered[row + x] {
                            sum += f64::from(values[row + x]);
                            count += 1;
                        }
                    }
                }
                if count > 0 {
                    let i = cy * cw + cx;
                    out_values[i] = (sum / f64::from(count)) as f32;
                    out_covered[i] = true;
                }
            }
        }
        Self {
            width: cw,
            height: ch,
            values: out_values,
            covered: out_covered,
        }
    }
}

/// Bilinear taps of a fine index in the level one coarser: the centre of
/// fine texel `i` is at coarse coordinate `i / 2 - 0.25` (texel centres at
/// integers), so an even `i = 2k` takes `0.25` of `k - 1` and `0.75` of `k`,
/// an odd `i = 2k + 1` takes `0.75` of `k` and `0.25` of `k + 1`, clamped to
/// the level. Missing children of an odd-sized level do not shift this
/// mapping: coarse texel `k` always spans fine texels `2k` and `2k + 1`.
#[inline]
fn taps(i: usize, coarse_len: usize) -> (usize, usize, f64) {
    let k = i / 2;
    let last = coarse_len - 1;
    if i.is_multiple_of(2) {
        (k.saturating_sub(1), k.min(last), 0.25)
    } else {
        (k.min(last), (k + 1).min(last), 0.75)
    }
}

/// Fills the uncovered texels of a level with the bilinear interpolation of
/// the complete coarser level; covered texels are not written.
fn push(values: &mut [f32], covered: &[bool], width: usize, height: usize, coarse: &Level) {
    let cw = coarse.width;
    for y in 0..height {
        let row = y * width;
        let covered_row = &covered[row..row + width];
        if covered_row.iter().all(|&c| c) {
            continue;
        }
        let (y0, y1, wy0) = taps(y, coarse.height);
        let wy1 = 1.0 - wy0;
        let r0 = &coarse.values[y0 * cw..(y0 + 1) * cw];
        let r1 = &coarse.values[y1 * cw..(y1 + 1) * cw];
        let out_row = &mut values[row..row + width];
        for (x, (out, &is_covered)) in out_row.iter_mut().zip(covered_row).enumerate() {
            if is_covered {
                continue;
            }
            let (x0, x1, wx0) = taps(x, cw);
            let wx1 = 1.0 - wx0;
            let top = wx0 * f64::from(r0[x0]) + wx1 * f64::from(r0[x1]);
            let bottom = wx0 * f64::from(r1[x0]) + wx1 * f64::from(r1[x1]);
            *out = (wy0 * top + wy1 * bottom) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0.123456789 as an `f32`: a value with all mantissa bits in use.
    const ODD: f32 = 0.123_456_79;

    /// Deterministic pseudo-random values in [0, 1).
    fn noise(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 40) as f32) / ((1u64 << 24) as f32)
            })
            .collect()
    }

    /// A coverage pattern with covered and empty texels spread around.
    fn pattern(width: usize, height: usize) -> Vec<bool> {
        (0..width * height)
            .map(|i| {
                let (x, y) = (i % width, i / width);
                (x * 7 + y * 3) % 5 < 2
            })
            .collect()
    }

    fn check_filled(width: usize, height: usize) {
        let covered = pattern(width, height);
        assert!(covered.iter().any(|&c| c) && covered.iter().any(|&c| !c));
        let mut values = noise(width * height, (width * 31 + height) as u64);
        for (v, &c) in values.iter_mut().zip(&covered) {
            if c {
                *v = *v * 0.5 + ODD;
            } else {
                *v = f32::NAN; // empty texels may hold anything
            }
        }
        let before = values.clone();
        push_pull(&mut values, &covered, width, height);
        let (min, max) = before
            .iter()
            .zip(&covered)
            .filter(|(_, &c)| c)
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), (&v, _)| {
                (lo.min(v), hi.max(v))
            });
        for i in 0..values.len() {
            assert!(!values[i].is_nan(), "{width}x{height}: texel {i} is NaN");
            assert!(
                values[i] >= min && values[i] <= max,
                "{width}x{height}: texel {i} = {} outside [{min}, {max}]",
                values[i]
            );
            if covered[i] {
                assert_eq!(
                    values[i].to_bits(),
                    before[i].to_bits(),
                    "covered texel {i} changed"
                );
            }
        }
    }

    #[test]
    fn default_options_enable_padding() {
        assert_eq!(Padding::default(), Padding::PushPull);
    }

    #[test]
    fn fills_4x4() {
        check_filled(4, 4);
    }

    #[test]
    fn fills_5x3() {
        check_filled(5, 3);
    }

    #[test]
    fn fills_1x7() {
        check_filled(1, 7);
    }

    #[test]
    fn fills_7x1_and_odd_sizes() {
        for (w, h) in [(7, 1), (3, 3), (9, 5), (17, 33), (64, 3), (2, 1), (1, 2)] {
            check_filled(w, h);
        }
    }

    #[test]
    fn covered_texels_unchanged_bit_for_bit() {
        let (w, h) = (5, 3);
        let covered = [
            true, false, false, true, false, //
            false, false, true, false, false, //
            false, false, false, false, true,
        ];
        let mut values = vec![0.0f32; w * h];
        let originals = [ODD, 0.987_654_3, 0.333_333_34, 0.777_777_7];
        let mut k = 0;
        for (v, &c) in values.iter_mut().zip(&covered) {
            if c {
                *v = originals[k];
                k += 1;
            }
        }
        let before = values.clone();
        push_pull(&mut values, &covered, w, h);
        for i in 0..w * h {
            if covered[i] {
                assert_eq!(values[i].to_bits(), before[i].to_bits());
            }
        }
    }

    #[test]
    fn constant_image_stays_constant() {
        for (w, h) in [(4, 4), (5, 3), (1, 7), (13, 11)] {
            let c = ODD;
            let covered = pattern(w, h);
            let mut values: Vec<f32> = covered.iter().map(|&k| if k { c } else { -5.0 }).collect();
            push_pull(&mut values, &covered, w, h);
            for &v in &values {
                assert_eq!(v.to_bits(), c.to_bits(), "{w}x{h}: {v} != {c}");
            }
        }
    }

    #[test]
    fn single_covered_texel_fills_everything() {
        for (w, h, at) in [(4, 4, 5), (5, 3, 14), (1, 7, 0), (8, 8, 63), (6, 9, 20)] {
            let mut covered = vec![false; w * h];
            covered[at] = true;
            let mut values = vec![0.0f32; w * h];
            values[at] = ODD;
            push_pull(&mut values, &covered, w, h);
            for &v in &values {
                assert_eq!(v.to_bits(), ODD.to_bits(), "{w}x{h}");
            }
        }
    }

    #[test]
    fn all_uncovered_fills_with_open_accessibility() {
        for (w, h) in [(4, 4), (5, 3), (1, 7), (1, 1)] {
            let covered = vec![false; w * h];
            let mut values = vec![f32::NAN; w * h];
            push_pull(&mut values, &covered, w, h);
            assert!(values.iter().all(|&v| v == EMPTY_MAP_VALUE));
            assert_eq!(EMPTY_MAP_VALUE, 1.0);
        }
    }

    #[test]
    fn all_covered_is_a_no_op() {
        let (w, h) = (5, 3);
        let covered = vec![true; w * h];
        let mut values = noise(w * h, 7);
        values[3] = f32::NAN; // even a NaN is left alone
        let before: Vec<u32> = values.iter().map(|v| v.to_bits()).collect();
        push_pull(&mut values, &covered, w, h);
        let after: Vec<u32> = values.iter().map(|v| v.to_bits()).collect();
        assert_eq!(before, after);
    }

    #[test]
    fn empty_size_is_a_no_op() {
        push_pull(&mut [], &[], 0, 5);
        push_pull(&mut [], &[], 3, 0);
    }

    #[test]
    #[should_panic]
    fn mismatched_lengths_panic() {
        push_pull(&mut [0.0; 3], &[true; 4], 2, 2);
    }

    #[test]
    fn step_is_kept_and_gap_filled_in_between() {
        // Columns 0..4 covered at 0.25, columns 7..11 covered at 0.75,
        // columns 4..7 empty.
        let (w, h) = (11, 5);
        let mut values = vec![0.0f32; w * h];
        let mut covered = vec![false; w * h];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if x < 4 {
                    covered[i] = true;
                    values[i] = 0.25;
                } else if x >= 7 {
                    covered[i] = true;
                    values[i] = 0.75;
                }
            }
        }
        push_pull(&mut values, &covered, w, h);
        for y in 0..h {
            let row = &values[y * w..(y + 1) * w];
            assert!(row[..4].iter().all(|&v| v == 0.25), "row {y}: {row:?}");
            assert!(row[7..].iter().all(|&v| v == 0.75), "row {y}: {row:?}");
            for x in 4..7 {
                assert!(row[x] >= 0.25 && row[x] <= 0.75, "row {y}: {row:?}");
            }
            // The gap rises from the low side to the high side.
            assert!(row[4] <= row[5] && row[5] <= row[6], "row {y}: {row:?}");
            assert!(row[4] < row[6], "row {y}: {row:?}");
        }
    }

    #[test]
    fn fill_is_smooth_away_from_a_single_island() {
        // A covered ramp in the middle; the fill outside must not jump by
        // more than a few ramp steps (1/32 each) between neighbours.
        let (w, h) = (32, 32);
        let mut values = vec![0.0f32; w * h];
        let mut covered = vec![false; w * h];
        for y in 12..20 {
            for x in 12..20 {
                covered[y * w + x] = true;
                values[y * w + x] = x as f32 / 32.0;
            }
        }
        push_pull(&mut values, &covered, w, h);
        for y in 0..h {
            for x in 1..w {
                let d = (values[y * w + x] - values[y * w + x - 1]).abs();
                assert!(d <= 0.1, "jump {d} at ({x}, {y})");
            }
        }
    }
}
