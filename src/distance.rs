//! The max distance δ: as the user states it ([`MaxDistance`]), and as every
//! stage reads it, resolved once to world units ([`Delta`]).
//!
//! Why two types: a user says "10% of the scene", a stage needs metres. The
//! pipeline resolves the one into the other exactly once, against the scene's
//! bounds, and passes the [`Delta`] to the plan, the evaluator and the ray
//! tracer alike, so no stage re-derives δ from another form of it.

use std::fmt;

/// Maximum obscurance distance δ as configured. Default: [`MaxDistance::DEFAULT`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaxDistance {
    /// A fraction of the scene's bounding-box diagonal (`10%` = 0.1).
    SceneFraction(f32),
    /// World units.
    World(f32),
    /// δ = ∞: g_P omitted, one-sided test kept (spec §3.5).
    Infinite,
}

impl MaxDistance {
    /// The default: 10% of the scene's bounding-box diagonal.
    pub const DEFAULT: MaxDistance = MaxDistance::SceneFraction(0.1);
    /// The default as the command line and `aobake.toml` spell it.
    pub const DEFAULT_TEXT: &'static str = "10%";

    /// δ in world units for a scene whose bounding-box diagonal is `scene_diagonal`.
    pub fn resolve(self, scene_diagonal: f32) -> Result<Delta, DistanceError> {
        match self {
            MaxDistance::SceneFraction(f) => Delta::world(f * scene_diagonal),
            MaxDistance::World(w) => Delta::world(w),
            MaxDistance::Infinite => Ok(Delta::INFINITE),
        }
    }
}

impl Default for MaxDistance {
    fn default() -> Self {
        MaxDistance::DEFAULT
    }
}

impl fmt::Display for MaxDistance {
    /// The form [`MaxDistance::from_str`](std::str::FromStr::from_str) reads back: `0.5`, `10%` or `inf`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MaxDistance::SceneFraction(x) => write!(f, "{}%", x * 100.0),
            MaxDistance::World(w) => write!(f, "{w}"),
            MaxDistance::Infinite => f.write_str("inf"),
        }
    }
}

impl std::str::FromStr for MaxDistance {
    type Err = DistanceError;

    /// Parses world units (`0.5`), a percentage of the scene diagonal (`10%`) or `inf`.
    fn from_str(s: &str) -> Result<Self, DistanceError> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("inf") || t.eq_ignore_ascii_case("infinite") {
            return Ok(MaxDistance::Infinite);
        }
        let bad = || DistanceError::Syntax { text: s.to_owned() };
        if let Some(p) = t.strip_suffix('%') {
            let v: f32 = p.trim().parse().map_err(|_| bad())?;
            if !(v > 0.0 && v.is_finite()) {
                return Err(DistanceError::NotPositive { text: s.to_owned() });
            }
            return Ok(MaxDistance::SceneFraction(v / 100.0));
        }
        let v: f32 = t.parse().map_err(|_| bad())?;
        if !(v > 0.0 && v.is_finite()) {
            return Err(DistanceError::NotPositive { text: s.to_owned() });
        }
        Ok(MaxDistance::World(v))
    }
}

/// δ resolved to world units: finite and > 0, or infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Delta(Option<f32>);

impl Delta {
    /// No falloff: every occluder counts at any distance.
    pub const INFINITE: Delta = Delta(None);

    /// A finite δ in world units; it must be finite and > 0.
    pub fn world(d: f32) -> Result<Delta, DistanceError> {
        if d.is_finite() && d > 0.0 {
            Ok(Delta(Some(d)))
        } else {
            Err(DistanceError::NotPositiveWorld { value: d })
        }
    }

    /// δ in world units, `None` when infinite.
    pub fn finite(self) -> Option<f32> {
        self.0
    }
}

/// Why a max distance is not usable.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DistanceError {
    /// Neither world units, a percentage nor `inf`.
    #[error("expected world units (0.5), a percentage (10%) or inf, got {text:?}")]
    Syntax {
        /// What was given.
        text: String,
    },
    /// Where only world units are meaningful (no scene to take a share of).
    #[error("expected world units (e.g. 0.5), got {text:?}")]
    NotWorldUnits {
        /// What was given.
        text: String,
    },
    /// Zero, negative or not finite, as written.
    #[error("a max distance must be > 0, got {text:?}")]
    NotPositive {
        /// What was given.
        text: String,
    },
    /// Resolved to zero, a negative or a non-finite length (e.g. a percentage of a flat, empty scene).
    #[error("the max distance must be a positive finite length, got {value} world units")]
    NotPositiveWorld {
        /// The resolved length.
        value: f32,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forms_parse_and_print_back() {
        for (text, value) in [
            ("10%", MaxDistance::SceneFraction(0.1)),
            ("0.5", MaxDistance::World(0.5)),
            ("inf", MaxDistance::Infinite),
        ] {
            assert_eq!(text.parse::<MaxDistance>(), Ok(value));
            assert_eq!(value.to_string().parse::<MaxDistance>(), Ok(value));
        }
        assert_eq!(MaxDistance::DEFAULT_TEXT.parse(), Ok(MaxDistance::DEFAULT));
        for bad in ["-1", "0%", "abc", "nan", ""] {
            assert!(bad.parse::<MaxDistance>().is_err(), "{bad}");
        }
    }

    #[test]
    fn resolves_once_to_world_units() {
        assert_eq!(
            MaxDistance::SceneFraction(0.1)
                .resolve(20.0)
                .unwrap()
                .finite(),
            Some(2.0)
        );
        assert_eq!(
            MaxDistance::World(0.5).resolve(1e9).unwrap().finite(),
            Some(0.5)
        );
        assert_eq!(MaxDistance::Infinite.resolve(0.0), Ok(Delta::INFINITE));
        assert!(MaxDistance::SceneFraction(0.1).resolve(0.0).is_err());
    }
}
