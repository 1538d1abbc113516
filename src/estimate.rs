//! The memory estimate: what a bake will hold at its peak, predicted from
//! counts known before the big allocations (triangles, texels, the plan's
//! size sampled from a few thousand groups), and checked against the
//! [`crate::memory::Budget`] so that a bake too big for the machine is
//! refused with a message instead of being killed half-way.
//!
//! Why a model of the stages and not a formula fitted to totals: each term
//! is one buffer a stage allocates, sized from `size_of` of what it holds,
//! so the estimate says which part to lower (map size, distance, occluder
//! scope). Two terms are measured instead, because their buffers belong to
//! crates we call: the unwrap's working set per triangle (uvunwrap) and the
//! ray tracer's BVH per occluder (obvhs). The measured peaks they come from
//! are in `docs/performance.md`.
//!
//! The stages of one object run one after another and free their working
//! memory, so an object's peak is its retained data plus the largest
//! stage's working set; objects run one at a time, so a bake's peak is the
//! largest object's on top of what the loaded scene holds.

use crate::memory::Bytes;

/// uvunwrap's working set per triangle unwrapped, and the UVs it leaves
/// (measured: peak resident through the unwrap stage over its triangles,
/// stanford-dragon-100k and stanford-bunny).
const UNWRAP_PER_TRIANGLE: u64 = 700;
/// Bake UVs, receiver triangles and the per-primitive copies kept after the
/// unwrap, per triangle (two `UvTriangle`s' worth with the vertex copies).
const UVS_PER_TRIANGLE: u64 = 160;
/// One occluder triangle, world space.
const OCCLUDER: u64 = 36;
/// One prepared occluder of the CPU analytic sum (`PreparedOccluder`).
const PREPARED: u64 = 104;
/// The CPU G-buffer per texel: position, normal, coverage.
const GBUFFER_TEXEL: u64 = 25;
/// One plan triple (group, tile, mask).
const TRIPLE: u64 = 12;
/// The plan's collect holds chunks and the final vector at once.
const PLAN_COLLECT: f64 = 1.6;
/// The CPU sum's per-tile lists, per triple.
const PER_TILE: u64 = 8;
/// Sums, maxima and the resolved map, per texel, while evaluating.
const EVAL_TEXEL: u64 = 12;
/// The ray tracer's triangles and BVH (obvhs CWBVH build, and its decoded
/// copy) per occluder, flipped copies included: the peak less what was held
/// before the rays, release build, 256², 2026-12-23: 218 B on dragon-100k
/// (200k occluders), 211 B on dragon-vcg-23k (48k); rounded up. (400, an
/// earlier figure, put the estimate 37% over dragon-100k's peak.)
const BVH_PER_OCCLUDER: u64 = 240;
/// The map (4) and coverage (1), the push-pull pyramid (value and weight,
/// 8 × 1/3), the EXR's sample copy and output (about 6) and the PNG's
/// (about 3), per texel.
const WRITE_TEXEL: u64 = 17;

/// What one object's stages will allocate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObjectCounts {
    /// Its triangles (receivers).
    pub triangles: u64,
    /// Whether its UVs are unwrapped (false: an existing set, `--texcoord`).
    pub unwrap: bool,
    /// Occluder triangles its texels see.
    pub occluders: u64,
    /// Texels of its map.
    pub texels: u64,
    /// Plan triples (from [`crate::stages::plan::estimate_triples`]; 0 when
    /// not yet known, which makes the estimate a lower bound).
    pub triples: u64,
    /// Whether the analytic sum runs on the CPU (it prepares occluders and
    /// per-tile lists there).
    pub cpu_sum: bool,
    /// Whether rays run after the sum (the union, or the ray tracer).
    pub rays: bool,
    /// Whether the plan is built and held in the measured resident set (the
    /// check made after the plan: only the later stages are estimated).
    pub plan_built: bool,
}

/// An estimated peak and its parts.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// The peak: what the scene holds plus the largest stage's working set.
    pub total: Bytes,
    /// Named parts that add up to the total, largest first.
    pub parts: Vec<(&'static str, Bytes)>,
}

impl MemoryEstimate {
    /// The peak of baking one object after `resident` bytes (the loaded
    /// scene and its occluders) are held. With `measured_after_gbuffer`,
    /// `resident` was read after the object's unwrap and G-buffer, so it
    /// already holds their data (and whatever the allocator kept of the
    /// unwrap's working set): only the stages still to come are estimated.
    pub fn object(resident: Bytes, c: &ObjectCounts, measured_after_gbuffer: bool) -> Self {
        let c = &if measured_after_gbuffer {
            ObjectCounts {
                unwrap: false,
                triangles: 0,
                ..*c
            }
        } else {
            *c
        };
        let unwrap = if c.unwrap {
            UNWRAP_PER_TRIANGLE * c.triangles
        } else {
            0
        };
        let uvs = UVS_PER_TRIANGLE * c.triangles;
        let (occluders, gbuffer) = if measured_after_gbuffer {
            (0, 0)
        } else {
            (OCCLUDER * c.occluders, GBUFFER_TEXEL * c.texels)
        };
        let plan = if c.plan_built { 0 } else { TRIPLE * c.triples };
        let plan_build = (plan as f64 * PLAN_COLLECT) as u64;
        let sum = EVAL_TEXEL * c.texels
            + if c.cpu_sum {
                PREPARED * c.occluders + PER_TILE * c.triples
            } else {
                0
            };
        let rays = if c.rays {
            BVH_PER_OCCLUDER * c.occluders + EVAL_TEXEL * c.texels
        } else {
            0
        };
        // The G-buffer is freed before padding: measured in `resident`, it
        // is given back here.
        let write = if measured_after_gbuffer {
            (WRITE_TEXEL * c.texels).saturating_sub(GBUFFER_TEXEL * c.texels)
        } else {
            WRITE_TEXEL * c.texels
        };
        // The retained data under each stage, and that stage's own part.
        let held = uvs + occluders;
        let stages: [(&'static str, u64, u64); 5] = [
            ("unwrap (uvunwrap working set)", 0, unwrap),
            ("plan being built", held + gbuffer, plan_build),
            ("analytic sum", held + gbuffer + plan, sum),
            ("rays (BVH and texels)", held + gbuffer + plan, rays),
            ("maps and files", held + plan, write),
        ];
        let (name, under, own) = stages
            .iter()
            .copied()
            .max_by_key(|(_, under, own)| under + own)
            .expect("five stages");
        let mut parts = vec![(
            if measured_after_gbuffer {
                "held now"
            } else {
                "loaded scene"
            },
            resident,
        )];
        if held > 0 && under > 0 {
            parts.push(("uvs and occluders", Bytes(held)));
        }
        if under > held {
            let rest = under - held;
            parts.push((
                if measured_after_gbuffer {
                    "plan"
                } else {
                    "g-buffer and plan"
                },
                Bytes(rest),
            ));
        }
        parts.push((name, Bytes(own)));
        parts.retain(|p| p.1 .0 > 0);
        parts.sort_by_key(|p| std::cmp::Reverse(p.1));
        MemoryEstimate {
            total: Bytes(resident.0 + under + own),
            parts,
        }
    }

    /// What to lower when the estimate's largest stage does not fit.
    pub fn advice(&self) -> &'static str {
        let largest = self
            .parts
            .iter()
            .find(|p| p.0 != "loaded scene" && p.0 != "held now")
            .map_or("", |p| p.0);
        if largest.starts_with("unwrap") {
            "bake on an existing texture coordinate set, or split the mesh"
        } else if largest.starts_with("plan") || largest.starts_with("analytic") {
            "lower the max distance or the map size, or raise the memory limit"
        } else if largest.starts_with("rays") {
            "bake self-occlusion only, or lower the map size, or raise the memory limit"
        } else {
            "lower the map size, or raise the memory limit"
        }
    }

    /// The parts as `name 1.2 GiB, name 300 MiB, ...`.
    pub fn describe(&self) -> String {
        self.parts
            .iter()
            .map(|(n, b)| format!("{n} {b}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts() -> ObjectCounts {
        ObjectCounts {
            triangles: 100_000,
            unwrap: true,
            occluders: 100_000,
            texels: 1 << 20,
            triples: 10_000_000,
            cpu_sum: true,
            rays: true,
            plan_built: false,
        }
    }

    #[test]
    fn the_peak_is_the_held_data_plus_the_largest_stage() {
        let c = counts();
        let e = MemoryEstimate::object(Bytes(10 << 20), &c, false);
        // The analytic sum: held uvs, occluders, g-buffer and plan, plus its own.
        let held = 160 * 100_000 + 36 * 100_000 + 25 * (1 << 20) + 12 * 10_000_000;
        let own = 12 * (1 << 20) + 104 * 100_000 + 8 * 10_000_000;
        assert_eq!(e.total.0, (10 << 20) + held + own);
        assert_eq!(e.parts.iter().map(|p| p.1 .0).sum::<u64>(), e.total.0);
    }

    #[test]
    fn parts_name_what_is_held_and_the_largest_stage() {
        let e = MemoryEstimate::object(Bytes(10 << 20), &counts(), true);
        let names: Vec<_> = e.parts.iter().map(|p| p.0).collect();
        assert_eq!(names, ["plan", "analytic sum", "held now"]);
    }

    #[test]
    fn every_count_moves_the_estimate() {
        let base = MemoryEstimate::object(Bytes(0), &counts(), false).total;
        for change in [
            |c: &mut ObjectCounts| c.texels *= 4,
            |c: &mut ObjectCounts| c.triples *= 2,
            |c: &mut ObjectCounts| c.occluders *= 8,
        ] {
            let mut c = counts();
            change(&mut c);
            assert!(MemoryEstimate::object(Bytes(0), &c, false).total > base);
        }
        let mut c = counts();
        c.triples = 0;
        c.texels = 1 << 10;
        c.occluders = 1000;
        // Then the unwrap is the largest stage.
        let e = MemoryEstimate::object(Bytes(0), &c, false);
        assert_eq!(e.total.0, 700 * 100_000);
        assert!(
            e.advice().starts_with("bake on an existing"),
            "{}",
            e.advice()
        );
        let plan = MemoryEstimate::object(Bytes(10 << 20), &counts(), true);
        assert!(plan.advice().starts_with("lower the max distance"));
    }

    #[test]
    fn after_the_gbuffer_only_the_later_stages_are_added() {
        let c = counts();
        let e = MemoryEstimate::object(Bytes(100 << 20), &c, true);
        let own = 12 * (1 << 20) + 104 * 100_000 + 8 * 10_000_000;
        assert_eq!(e.total.0, (100 << 20) + 12 * 10_000_000 + own);
    }
}
