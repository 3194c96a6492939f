//! Adaptive subgoal resolution (the paper's 4.2): refine the chain level by level until every
//! subgoal is reachable from its predecessor, max d̂ < H, or the hierarchy ends; or, for the
//! fixed-resolution ablations, always stop at one level.

use std::ops::RangeInclusive;

use serde::{Deserialize, Serialize};

/// Where the level loop stops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Resolution {
    /// At the first level whose largest d̂ is below H (the paper's method).
    Adaptive,
    /// At this level of the hierarchy, whatever d̂ says (1 = the first refinement; larger
    /// than the hierarchy: its finest level).
    Fixed(usize),
}

impl Resolution {
    /// Whether the loop stops after `level`, whose largest d̂ is `largest`, with H =
    /// `horizon`, among the levels `allowed`: never before the first, always at the last
    /// (the hierarchy's finest).
    pub fn stops(
        self,
        level: usize,
        largest: f64,
        horizon: f64,
        allowed: RangeInclusive<usize>,
    ) -> bool {
        level >= *allowed.end()
            || (level >= *allowed.start()
                && match self {
                    Self::Adaptive => largest < horizon,
                    Self::Fixed(at) => level >= at,
                })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_stops_once_every_segment_is_reachable_or_at_the_finest_level() {
        let r = Resolution::Adaptive;
        assert!(!r.stops(1, 12.0, 10.0, 0..=5));
        assert!(r.stops(2, 9.9, 10.0, 0..=5));
        assert!(r.stops(5, 30.0, 10.0, 0..=5));
        // Not before the first allowed level, whatever d̂ says; at the last, whatever it says.
        assert!(!r.stops(2, 9.9, 10.0, 3..=5));
        assert!(r.stops(5, 30.0, 10.0, 3..=5));
    }

    #[test]
    fn fixed_stops_at_its_level_only() {
        let r = Resolution::Fixed(3);
        assert!(!r.stops(2, 0.0, 10.0, 0..=5));
        assert!(r.stops(3, 99.0, 10.0, 0..=5));
        assert!(Resolution::Fixed(9).stops(5, 0.0, 10.0, 0..=5));
    }
}
