//! Stencil object ids and groups of 255 (thesis §3.1.3–3.1.5, spec §7.3).
//!
//! Why: the volume pass skips pixels whose stencil equals the volume's own
//! object id, because their self-occlusion is already in the baked map. The
//! stencil has 8 bits; id 0 is reserved for the background and for objects
//! without a map, so at most 255 baked objects fit at once. With more, the
//! baked objects are split into groups of 255: for each group the stencil is
//! cleared and re-filled with that group's ids before its volumes are drawn
//! ("recalculate the stencil id buffer every 255th object").

/// An 8-bit stencil object id; 0 means "no baked map here" (never culled).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObjectId(pub u8);

impl ObjectId {
    /// The id of the background and of dynamic (unbaked) objects.
    pub const NONE: ObjectId = ObjectId(0);
}

/// Baked objects per stencil group (ids 1..=255).
pub const GROUP_SIZE: usize = 255;

/// Where one instance sits in the stencil scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StencilSlot {
    /// Group index (0 for dynamic instances, which are drawn with compare Always).
    pub group: usize,
    /// Stencil id inside the group; [`ObjectId::NONE`] for dynamic instances.
    pub id: ObjectId,
}

/// Assigns stencil slots: baked instances (`true`) get ids 1..=255 in order,
/// a new group every 255; dynamic ones (`false`) get id 0 in group 0.
/// Returns the slots and the number of groups (at least 1).
pub fn assign(baked: impl IntoIterator<Item = bool>) -> (Vec<StencilSlot>, usize) {
    let mut k = 0usize;
    let slots: Vec<StencilSlot> = baked
        .into_iter()
        .map(|b| {
            if b {
                let slot = StencilSlot {
                    group: k / GROUP_SIZE,
                    id: ObjectId((k % GROUP_SIZE + 1) as u8),
                };
                k += 1;
                slot
            } else {
                StencilSlot {
                    group: 0,
                    id: ObjectId::NONE,
                }
            }
        })
        .collect();
    (slots, k.div_ceil(GROUP_SIZE).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_within_a_group_and_never_zero_for_baked() {
        let flags: Vec<bool> = (0..700).map(|i| i % 7 != 3).collect();
        let (slots, groups) = assign(flags.iter().copied());
        let baked = flags.iter().filter(|&&b| b).count();
        assert_eq!(groups, baked.div_ceil(255));
        for g in 0..groups {
            let mut seen = std::collections::HashSet::new();
            for (s, &b) in slots.iter().zip(&flags) {
                if b && s.group == g {
                    assert_ne!(s.id, ObjectId::NONE);
                    assert!(seen.insert(s.id), "id {:?} twice in group {g}", s.id);
                }
            }
            assert!(seen.len() <= GROUP_SIZE);
        }
        for (s, &b) in slots.iter().zip(&flags) {
            if !b {
                assert_eq!(
                    *s,
                    StencilSlot {
                        group: 0,
                        id: ObjectId::NONE
                    }
                );
            }
        }
    }

    #[test]
    fn group_boundaries() {
        let (s, g) = assign(std::iter::repeat_n(true, 256));
        assert_eq!(g, 2);
        assert_eq!(
            s[254],
            StencilSlot {
                group: 0,
                id: ObjectId(255)
            }
        );
        assert_eq!(
            s[255],
            StencilSlot {
                group: 1,
                id: ObjectId(1)
            }
        );
        assert_eq!(assign(std::iter::empty()).1, 1);
        assert_eq!(assign([false, false]).1, 1);
    }
}
