//! Where the notebook lies against its goal, from keypoints alone: how far each cover is from
//! its place in the goal, whether it faces as there, and whether the notebook is on the table.
//! It names the states an episode stalls in (docs/results.md, the notebook's account).

use crate::notebook::table_margin;

/// A cover's mean keypoint distance to its place in the goal below which it counts as in
/// place, cm.
const IN_PLACE_CM: f64 = 3.0;

/// The notebook's placement against a goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Cover A's and cover B's mean keypoint distance to their places in the goal, cm.
    pub cover_cm: [f64; 2],
    /// Whether each cover faces the other way from the goal's (its normal turned past 90°).
    pub flipped: [bool; 2],
    /// Whether every keypoint lies above the table top, inside its footprint.
    pub on_table: bool,
}

impl Placement {
    /// The placement of `keypoints` against `goal` (the notebook's 10 keypoints, 30 values
    /// each: cover A's k0–k4, then cover B's k5–k9, corners first, centre last); `None` unless
    /// both hold 30 values.
    pub fn of(keypoints: &[f64], goal: &[f64]) -> Option<Self> {
        if keypoints.len() != 30 || goal.len() != 30 {
            return None;
        }
        let point =
            |values: &[f64], k: usize| [values[3 * k], values[3 * k + 1], values[3 * k + 2]];
        let cover = |first: usize| {
            let mean = (first..first + 5)
                .map(|k| distance(point(keypoints, k), point(goal, k)))
                .sum::<f64>()
                / 5.0;
            let normal = |values: &[f64]| {
                let [a, b, d] = [first, first + 1, first + 3].map(|k| point(values, k));
                cross(sub(b, a), sub(d, a))
            };
            (100.0 * mean, dot(normal(keypoints), normal(goal)) < 0.0)
        };
        let (a, b) = (cover(0), cover(5));
        let on_table = table_margin(keypoints.chunks_exact(3).map(|k| [k[0], k[1], k[2]])) >= 0.0;
        Some(Self {
            cover_cm: [a.0, b.0],
            flipped: [a.1, b.1],
            on_table,
        })
    }

    /// The placement's name: `at the goal`, `B in place, A out`, `A in place, B out`, `on the
    /// table, neither in place` or `off the table`.
    pub fn name(&self) -> &'static str {
        let [a, b] = self.cover_cm.map(|d| d < IN_PLACE_CM);
        match (self.on_table, a, b) {
            (_, true, true) => "at the goal",
            (false, _, _) => "off the table",
            (true, false, true) => "B in place, A out",
            (true, true, false) => "A in place, B out",
            (true, false, false) => "on the table, neither in place",
        }
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot(sub(a, b), sub(a, b)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cover's five keypoints: a 0.2 × 0.14 m rectangle at `origin` (its corners in order
    /// around, then its centre), facing up or down.
    fn cover(origin: [f64; 3], up: bool) -> Vec<f64> {
        let w = if up { 0.14 } else { -0.14 };
        let corners = [[0.0, 0.0], [0.2, 0.0], [0.2, w], [0.0, w], [0.1, w / 2.0]];
        corners
            .iter()
            .flat_map(|[x, y]| [origin[0] + x, origin[1] + y, origin[2]])
            .collect()
    }

    #[test]
    fn the_placements_are_told_apart() {
        let goal = [
            cover([0.4, -0.1, 0.31], true),
            cover([0.4, -0.1, 0.32], false),
        ]
        .concat();
        let at_goal = Placement::of(&goal, &goal).unwrap();
        assert_eq!(at_goal.name(), "at the goal");
        assert_eq!((at_goal.cover_cm, at_goal.flipped), ([0.0; 2], [false; 2]));
        // Cover A opened out beside B, face down: B in place, A flipped and out.
        let open = [
            cover([0.4, 0.04, 0.31], false),
            cover([0.4, -0.1, 0.32], false),
        ]
        .concat();
        let placement = Placement::of(&open, &goal).unwrap();
        assert_eq!(placement.name(), "B in place, A out");
        assert_eq!(placement.flipped, [true, false]);
        assert!(placement.cover_cm[0] > 10.0);
        // The same shape moved 5 cm: neither in place; on the floor: off the table.
        let moved: Vec<f64> = goal
            .chunks(3)
            .flat_map(|k| [k[0] + 0.05, k[1], k[2]])
            .collect();
        assert_eq!(
            Placement::of(&moved, &goal).unwrap().name(),
            "on the table, neither in place"
        );
        let floor: Vec<f64> = goal.chunks(3).flat_map(|k| [k[0], k[1], 0.01]).collect();
        assert_eq!(
            Placement::of(&floor, &goal).unwrap().name(),
            "off the table"
        );
        // Not a notebook's keypoints: no placement.
        assert_eq!(Placement::of(&goal[..27], &goal), None);
    }
}
