//! Maps as values: a [`MapSize`] that is valid by construction and an
//! [`AoMap`] that carries its size and coverage with its texels.
//!
//! Why: a map used to travel as `(Vec<f32>, n, n)` and a size as a bare `u32`
//! checked in three places; now the range is declared here once and every
//! reader of a map gets its size and which texels were computed with it.
//!
//! Texel (i, j) is centred at uv ((i + 0.5) / n, (j + 0.5) / n), v = 0 is the
//! top row, and a texel stores accessibility: 1 = open, 0 = occluded.

use std::fmt;

/// The edge of a square map in texels, within [`MapSize::MIN`]..=[`MapSize::MAX`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MapSize(u32);

impl MapSize {
    /// The smallest map edge, texels.
    pub const MIN: u32 = 16;
    /// The largest map edge, texels.
    pub const MAX: u32 = 8192;
    /// The default map edge: 1024 texels.
    pub const DEFAULT: MapSize = MapSize(1024);

    /// A map of `edge × edge` texels.
    pub fn new(edge: u32) -> Result<MapSize, MapSizeError> {
        if (Self::MIN..=Self::MAX).contains(&edge) {
            Ok(MapSize(edge))
        } else {
            Err(MapSizeError { edge })
        }
    }

    /// The edge in texels.
    pub fn get(self) -> u32 {
        self.0
    }

    /// The edge in texels, as an index type.
    pub fn edge(self) -> usize {
        self.0 as usize
    }

    /// Texels in the map (edge²).
    pub fn texels(self) -> usize {
        self.edge() * self.edge()
    }
}

impl Default for MapSize {
    fn default() -> Self {
        MapSize::DEFAULT
    }
}

impl fmt::Display for MapSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{0}x{0}", self.0)
    }
}

/// A map edge outside [`MapSize::MIN`]..=[`MapSize::MAX`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "a map edge must be within {}..={} texels, got {edge}",
    MapSize::MIN,
    MapSize::MAX
)]
pub struct MapSizeError {
    /// The edge asked for.
    pub edge: u32,
}

/// An accessibility map: `size.texels()` values, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct AoMap {
    /// Its size.
    pub size: MapSize,
    /// Accessibility per texel (1 = open, 0 = occluded). Uncovered texels
    /// hold whatever the last stage gave them (padding fills them).
    pub texels: Vec<f32>,
    /// Which texels the bake computed (the rest is gutter).
    pub covered: Vec<bool>,
}

impl AoMap {
    /// Texels the bake computed.
    pub fn covered_count(&self) -> usize {
        self.covered.iter().filter(|&&c| c).count()
    }

    /// Bilinear sample at glTF uv (texel centres at (i + 0.5) / n), clamped at the edges.
    pub fn sample_bilinear(&self, uv: [f32; 2]) -> f32 {
        let n = self.size.edge();
        let map = &self.texels;
        let f = |t: f32| (t * n as f32 - 0.5).clamp(0.0, (n - 1) as f32);
        let (x, y) = (f(uv[0]), f(uv[1]));
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(n - 1), (y0 + 1).min(n - 1));
        let (tx, ty) = (x - x0 as f32, y - y0 as f32);
        let at = |i: usize, j: usize| map[j * n + i];
        let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
        let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
        top * (1.0 - ty) + bottom * ty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_range_is_enforced() {
        assert!(MapSize::new(MapSize::MIN - 1).is_err());
        assert!(MapSize::new(MapSize::MAX + 1).is_err());
        assert_eq!(MapSize::new(512).unwrap().texels(), 512 * 512);
        assert_eq!(MapSize::default().get(), 1024);
    }

    #[test]
    fn bilinear_hits_texel_centres_and_clamps() {
        let size = MapSize::new(16).unwrap();
        let texels: Vec<f32> = (0..256).map(|i| i as f32).collect();
        let map = AoMap {
            size,
            texels,
            covered: vec![true; 256],
        };
        assert_eq!(map.sample_bilinear([0.5 / 16.0, 0.5 / 16.0]), 0.0);
        assert_eq!(map.sample_bilinear([1.5 / 16.0, 0.5 / 16.0]), 1.0);
        assert_eq!(map.sample_bilinear([1.0 / 16.0, 0.5 / 16.0]), 0.5);
        assert_eq!(map.sample_bilinear([2.0, 2.0]), 255.0);
    }
}
