//! The packet walk's box tests eight lanes wide, with AVX, where the CPU
//! has it (checked once, in [`super::super::Wide::new`]).
//!
//! Why: a node's eight child boxes fill one 256-bit register per bound and
//! axis, half the instructions of the two SSE halves. The arithmetic is the
//! SSE path's lane for lane (the same subtractions, products, `min`/`max`
//! operand order and ordered ≤), so the masks, and the maps, are the same
//! bit for bit (tested against it). Only AVX is enabled, not FMA: a fused
//! multiply-add would round differently.

use std::arch::x86_64::*;

use glam::{Vec3, Vec4};

use super::super::{Node, Slab, Wide};
use super::{Rays, Relative};

/// [`Wide::walk_packet`] compiled with AVX, so that [`relative`] and
/// [`hits`] inline into it.
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
pub(super) unsafe fn walk_packet(
    wide: &Wide,
    o: Vec3,
    dirs: &[Vec3],
    t_max: f32,
    leaf: impl FnMut(usize, Rays) -> Rays,
) -> Rays {
    wide.walk_packet_with::<true>(o, dirs, t_max, leaf)
}

/// [`Relative::new`] eight lanes at a time.
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
#[inline]
pub(super) unsafe fn relative(node: &Node, o: &[Vec4; 3]) -> Relative {
    let mut rel = Relative {
        lo: [[Vec4::ZERO; 2]; 3],
        hi: [[Vec4::ZERO; 2]; 3],
        used: node.used as u32,
    };
    for axis in 0..3 {
        let oa = _mm256_set1_ps(o[axis].x);
        // [Vec4; 2] is eight contiguous f32 lanes.
        let lo = _mm256_loadu_ps(node.lo[axis].as_ptr().cast());
        let hi = _mm256_loadu_ps(node.hi[axis].as_ptr().cast());
        _mm256_storeu_ps(rel.lo[axis].as_mut_ptr().cast(), _mm256_sub_ps(lo, oa));
        _mm256_storeu_ps(rel.hi[axis].as_mut_ptr().cast(), _mm256_sub_ps(hi, oa));
    }
    rel
}

/// [`Slab::hits_relative`] eight lanes at a time.
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
#[inline]
pub(super) unsafe fn hits(slab: &Slab, node: &Relative) -> u32 {
    let mut near = _mm256_setzero_ps();
    let mut far = _mm256_set1_ps(slab.t_far.x);
    for axis in 0..3 {
        let inv = _mm256_set1_ps(slab.inv[axis].x);
        let a = _mm256_mul_ps(_mm256_loadu_ps(node.lo[axis].as_ptr().cast()), inv);
        let b = _mm256_mul_ps(_mm256_loadu_ps(node.hi[axis].as_ptr().cast()), inv);
        // glam's Vec4 max/min are _mm_max_ps/_mm_min_ps(self, rhs).
        near = _mm256_max_ps(near, _mm256_min_ps(a, b));
        far = _mm256_min_ps(far, _mm256_max_ps(a, b));
    }
    (_mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32) & node.used
}
