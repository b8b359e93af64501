//! [`SpaceBox`]: a box of space on the site, axis-aligned in the site frame
//! (metres, z up) — what a robot's motion sweeps, reserved against the
//! other robots' while it runs.

use serde::{Deserialize, Serialize};

/// An axis-aligned box in the site frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpaceBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl SpaceBox {
    /// The smallest box around `points` (`None` for none).
    pub fn around(points: impl IntoIterator<Item = [f64; 3]>) -> Option<SpaceBox> {
        let mut it = points.into_iter();
        let first = it.next()?;
        let mut b = SpaceBox { min: first, max: first };
        for p in it {
            b.include(p);
        }
        Some(b)
    }

    /// Grows to take `p` in.
    pub fn include(&mut self, p: [f64; 3]) {
        for i in 0..3 {
            self.min[i] = self.min[i].min(p[i]);
            self.max[i] = self.max[i].max(p[i]);
        }
    }

    /// The box around both.
    pub fn union(&self, o: &SpaceBox) -> SpaceBox {
        let mut b = *self;
        b.include(o.min);
        b.include(o.max);
        b
    }

    /// Whether the two come closer than `clearance` on every axis at once.
    pub fn overlaps(&self, o: &SpaceBox, clearance: f64) -> bool {
        (0..3).all(|i| self.min[i] < o.max[i] + clearance && o.min[i] < self.max[i] + clearance)
    }

    /// Its corners and the rest are finite, and min ≤ max.
    pub fn is_valid(&self) -> bool {
        (0..3).all(|i| self.min[i].is_finite() && self.max[i].is_finite() && self.min[i] <= self.max[i])
    }
}

/// Whether any box of `a` comes within `clearance` of any box of `b`.
pub fn any_overlap(a: &[SpaceBox], b: &[SpaceBox], clearance: f64) -> bool {
    a.iter().any(|x| b.iter().any(|y| x.overlaps(y, clearance)))
}
