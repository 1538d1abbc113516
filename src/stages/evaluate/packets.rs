//! Rays from one origin walked together, [`PACKET`] at a time.
//!
//! Why: the rays of a texel (dense tiles' 512, the ray tracer's) share
//! their origin, and in [`super::sampling::coherent_order`] neighbouring
//! rays share most of their walk: on stanford-dragon-100k's dense tiles at
//! 256², eight such rays visit 13.6 nodes together against 75 one by one,
//! sixteen 17 against 150 (counted by a temporary build). Packets of
//! [`PACKET`] = 32 took 4–9% less of dragon-100k's occlusion stage at 512²
//! than sixteen, and 64 no less than 32 (2026-12-24, interleaved runs).
//! Walked as a packet ([`super::wide::Wide::walk_packet`]), a node is
//! fetched, offset by the origin and its children ordered once for every
//! ray that meets it; a leaf's triangle shares the origin's part of its
//! Möller–Trumbore test ([`super::triangle::Tri::origin_part`]) and meets
//! the packet's open rays eight lanes at a time
//! ([`super::triangle::Lanes`]). Each ray keeps its own box and triangle
//! tests, the same operations as one by one, so a count is the same
//! number, bit for bit the same map. The
//! union's every-hit rays ([`Scene::front_hits_blocked_each`]) walk the
//! same way, no ray closed before its walk ends.

use glam::Vec3;

use super::choose::Tally;
use super::raytrace::Scene;
use super::triangle::{Lanes, Sides, Tri};
use super::wide::PACKET;

impl Scene {
    /// How many of the rays o + t·d (each d of `dirs` unit) [`Scene::blocks`]
    /// calls blocked, walked [`PACKET`] at a time through the decoded tree
    /// ([`super::wide::Wide::walk_packet`]; one by one where there is none). The same
    /// count as [`Scene::blocks`] ray by ray; faster where consecutive
    /// directions are near each other ([`super::sampling::coherent_order`]).
    pub(super) fn blocked_count(&self, o: Vec3, dirs: &[Vec3], t_max: f32, two_sided: bool) -> u32 {
        match two_sided {
            true => self.count_where(o, dirs, t_max, Sides::Both, |t| t.probed),
            false => self.count_where(o, dirs, t_max, Sides::Front, |_| true),
        }
    }

    /// [`Scene::blocked_count`], its work counted into `tally`
    /// ([`super::choose`]).
    pub(super) fn blocked_count_tallied(
        &self,
        o: Vec3,
        dirs: &[Vec3],
        t_max: f32,
        two_sided: bool,
        tally: &mut impl Tally,
    ) -> u32 {
        match two_sided {
            true => self.count_tallied(o, dirs, t_max, Sides::Both, |t| t.probed, tally),
            false => self.count_tallied(o, dirs, t_max, Sides::Front, |_| true, tally),
        }
    }

    /// How many of the rays o + t·d (d in `dirs`) [`Scene::any_hit_where`]
    /// calls blocked.
    pub(super) fn count_where(
        &self,
        o: Vec3,
        dirs: &[Vec3],
        t_max: f32,
        sides: Sides,
        keep: impl Fn(&Tri) -> bool,
    ) -> u32 {
        self.count_tallied(o, dirs, t_max, sides, keep, &mut ())
    }

    /// [`Scene::count_where`], its work counted into `tally`.
    #[inline(always)]
    fn count_tallied(
        &self,
        o: Vec3,
        dirs: &[Vec3],
        t_max: f32,
        sides: Sides,
        keep: impl Fn(&Tri) -> bool,
        tally: &mut impl Tally,
    ) -> u32 {
        let Some(wide) = &self.wide else {
            return dirs
                .iter()
                .filter(|&&d| self.any_hit_where(o, d, t_max, sides, &keep))
                .count() as u32;
        };
        let tris = &self.tris;
        let to = self.to_bvh;
        let mut blocked = 0;
        for packet in dirs.chunks(PACKET) {
            // As in any_hit_where: −0.0 components become +0.0.
            let d: [Vec3; PACKET] =
                std::array::from_fn(|r| packet[r.min(packet.len() - 1)] + Vec3::ZERO);
            let lanes = Lanes::new(&d, wide.avx());
            tally.packet();
            let closed = wide.walk_packet(to * o, &d[..packet.len()], to * t_max, |slot, rays| {
                tally.ray_offer(rays);
                let t = &tris[slot];
                if !keep(t) {
                    return 0;
                }
                t.hits_lanes(&t.origin_part(o), &lanes, rays, t_max, sides)
                    .0
            });
            blocked += closed.count_ones();
        }
        blocked
    }

    /// [`Scene::front_hits_blocked`] for every ray o + t·d of `dirs` (d
    /// unit), in their order, into `out` (cleared first): walked in packets
    /// where the scene has the decoded tree, the same pairs as ray by ray.
    pub(super) fn front_hits_blocked_each(
        &self,
        o: Vec3,
        dirs: &[Vec3],
        t_max: f32,
        two_sided: bool,
        out: &mut Vec<(u32, bool)>,
    ) {
        out.clear();
        let Some(wide) = &self.wide else {
            out.extend(
                dirs.iter()
                    .map(|&d| self.front_hits_blocked(o, d, t_max, two_sided)),
            );
            return;
        };
        let (tris, to) = (&self.tris, self.to_bvh);
        for packet in dirs.chunks(PACKET) {
            // As in front_hits_blocked: −0.0 components become +0.0.
            let d: [Vec3; PACKET] =
                std::array::from_fn(|r| packet[r.min(packet.len() - 1)] + Vec3::ZERO);
            let mut each = [(0u32, false); PACKET];
            let lanes = Lanes::new(&d, wide.avx());
            wide.walk_packet(to * o, &d[..packet.len()], to * t_max, |slot, rays| {
                let t = &tris[slot];
                // As in front_hits_blocked: a back side counts only for an
                // original, two-sided.
                let sides = match two_sided && t.probed {
                    true => Sides::Both,
                    false => Sides::Front,
                };
                let (hit, front) = t.hits_lanes(&t.origin_part(o), &lanes, rays, t_max, sides);
                let mut m = hit;
                while m != 0 {
                    let r = m.trailing_zeros() as usize;
                    m &= m - 1;
                    match front >> r & 1 == 1 {
                        true => {
                            each[r].0 += 1;
                            each[r].1 |= t.probed || !two_sided;
                        }
                        false => each[r].1 = true,
                    }
                }
                0 // never close a ray: count them all
            });
            out.extend_from_slice(&each[..packet.len()]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::signed;

    /// The packet count is the ray-by-ray count: random scenes of small
    /// triangles, some facing each way, origins among them, packets of up
    /// to 37 rays (full packets and a partial one), one- and two-sided,
    /// with flipped copies that two-sided rays pass; the scene walks the
    /// decoded tree (and, with it dropped, the one-by-one fallback).
    #[test]
    fn a_packet_counts_what_its_rays_count() {
        let mut rng = signed(41);
        let mut v = move || Vec3::new(rng(), rng(), rng());
        let tris: Vec<[Vec3; 3]> = (0..4000)
            .map(|_| {
                let c = v() * 2.0;
                [c + v() * 0.25, c + v() * 0.25, c + v() * 0.25]
            })
            .collect();
        let mut scene = Scene::with_copies(&tris, 3000);
        assert!(scene.wide.is_some());
        let (mut blocked, mut total, mut layered) = (0, 0, 0);
        for pass in 0..2 {
            for k in 0..400 {
                let o = v() * 2.0;
                let n = 1 + k % 37;
                let dirs: Vec<Vec3> = (0..n).map(|_| v().normalize_or(Vec3::Y)).collect();
                let t_max = [0.2, 1.0, f32::INFINITY][k % 3];
                for two_sided in [false, true] {
                    let one_by_one = dirs
                        .iter()
                        .filter(|&&d| scene.blocks(o, d, t_max, two_sided))
                        .count();
                    assert_eq!(
                        scene.blocked_count(o, &dirs, t_max, two_sided) as usize,
                        one_by_one,
                        "pass {pass} case {k} two-sided {two_sided}"
                    );
                    for sides in [Sides::Front, Sides::Back, Sides::Both] {
                        let plain = dirs
                            .iter()
                            .filter(|&&d| scene.any_hit(o, d, t_max, sides))
                            .count();
                        assert_eq!(
                            scene.count_where(o, &dirs, t_max, sides, |_| true) as usize,
                            plain
                        );
                    }
                    let mut each = Vec::new();
                    scene.front_hits_blocked_each(o, &dirs, t_max, two_sided, &mut each);
                    let plain: Vec<(u32, bool)> = dirs
                        .iter()
                        .map(|&d| scene.front_hits_blocked(o, d, t_max, two_sided))
                        .collect();
                    assert_eq!(each, plain, "pass {pass} case {k} two-sided {two_sided}");
                    layered += plain.iter().filter(|p| p.0 > 1).count();
                    blocked += one_by_one;
                    total += n;
                }
            }
            scene.wide = None;
        }
        assert!(
            blocked > total / 10 && blocked < total * 9 / 10,
            "{blocked} of {total}"
        );
        assert!(layered > total / 50, "{layered} rays meet two front sides");
    }

    /// Two-sided, the flipped copies change nothing the bake asks of the
    /// scene but the first look's front hits, so [`super::super::union`]
    /// leaves them out of its tree: a scene of originals with their copies
    /// and one of the originals alone give the same blocked counts, slices,
    /// contact probes and ray origins, bit for bit (one-sided, the copies
    /// do count: the check can tell).
    #[test]
    fn two_sided_the_copies_change_no_answer() {
        use crate::stages::evaluate::sampling::texel_frame;
        let mut rng = signed(43);
        let mut v = move || Vec3::new(rng(), rng(), rng());
        let originals: Vec<[Vec3; 3]> = (0..2000)
            .map(|_| {
                let c = v() * 2.0;
                [c + v() * 0.3, c + v() * 0.3, c + v() * 0.3]
            })
            .collect();
        let n = originals.len();
        let mut all = originals.clone();
        all.extend(originals.iter().map(|&[a, b, c]| [a, c, b]));
        let (with, alone) = (
            Scene::with_copies(&all, n),
            Scene::with_copies(&originals, n),
        );
        let (mut spans, mut differ_one_sided, mut blocked) = (Vec::new(), 0, 0);
        for k in 0..300u64 {
            let (o, nrm) = (v() * 2.0, v().normalize_or(Vec3::Z));
            let t_max = [0.3, 1.0, f32::INFINITY][k as usize % 3];
            let frame = texel_frame(nrm, 5, k);
            let dirs: Vec<Vec3> = (0..48).map(|_| v().normalize_or(nrm)).collect();
            let count = |s: &Scene, two| s.blocked_count(o, &dirs, t_max, two);
            assert_eq!(count(&with, true), count(&alone, true), "case {k}");
            blocked += count(&alone, true);
            differ_one_sided += (count(&with, false) != count(&alone, false)) as u32;
            let mut slice = |s: &Scene, two| s.sliced(o, frame, 16, t_max, two, &mut spans);
            assert_eq!(
                slice(&with, true).to_bits(),
                slice(&alone, true).to_bits(),
                "case {k}"
            );
            assert_eq!(
                with.contact(o, nrm, 0.05),
                alone.contact(o, nrm, 0.05),
                "case {k}"
            );
            let (a, b) = (
                with.ray_origin_below(o, nrm, 0.05, true),
                alone.ray_origin_below(o, nrm, 0.05, true),
            );
            assert_eq!((a.0.to_array(), a.1), (b.0.to_array(), b.1), "case {k}");
        }
        assert!(blocked > 300 * 48 / 10, "{blocked} rays blocked");
        assert!(
            differ_one_sided > 30,
            "one-sided, the copies changed {differ_one_sided} cases"
        );
    }
}
