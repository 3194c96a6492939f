//! Where the notebook lies against its goal, from keypoints alone: how far each cover is from
//! its place in the goal, whether it faces as there, and whether the notebook is on the table.
//! It names the states an episode stalls in (docs/results.md, the notebook's account). And
//! the hinge from keypoints ([`hinge_from_closed`]), which tells whether a trajectory closes
//! the notebook on the table ([`closes_on_table`]): the motion a dataset must hold for the
//! diffuser to learn it.

/// The table's top, metres.
pub(crate) const TABLE_TOP: f64 = 0.3;
/// The table's footprint: x range, then y range, metres.
pub(crate) const TABLE_FOOTPRINT: [[f64; 2]; 2] = [[0.35, 0.75], [-0.25, 0.25]];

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

/// Below this hinge angle from closed (degrees) the notebook counts as closed: the task's
/// success check.
const CLOSED_DEG: f64 = 15.0;
/// At this hinge angle from closed or more (degrees) the notebook counts as open.
const OPEN_DEG: f64 = 90.0;

/// The hinge's angle from closed, degrees (0: closed, 180: open flat), from the notebook's 10
/// keypoints: the angle between the two covers' spine-to-outer-edge directions; `None` unless
/// `keypoints` holds 30 values.
pub fn hinge_from_closed(keypoints: &[f64]) -> Option<f64> {
    if keypoints.len() != 30 {
        return None;
    }
    let (a, b) = (outward(keypoints, 0), outward(keypoints, 5));
    let cosine = dot(a, b) / (dot(a, a) * dot(b, b)).sqrt();
    Some(cosine.clamp(-1.0, 1.0).acos().to_degrees())
}

/// The direction from a cover's spine to its outer edge: the mid-point of its outer corners
/// less that of its spine-side ones (corners in order around, the spine's first), for the
/// cover whose keypoints start at `first` (0: A, 5: B) of the notebook's 30 values.
pub(crate) fn outward(keypoints: &[f64], first: usize) -> [f64; 3] {
    let point = |k: usize| [keypoints[3 * k], keypoints[3 * k + 1], keypoints[3 * k + 2]];
    let mid = |a: usize, b: usize| {
        let (a, b) = (point(first + a), point(first + b));
        std::array::from_fn(|c| 0.5 * (a[c] + b[c]))
    };
    sub(mid(2, 3), mid(0, 1))
}

/// Whether the notebook lies open on the table (the hinge 90° or more from closed) in one of
/// `states` (each the 10 keypoints) and closed on the table (within 15°) in a later one.
pub fn closes_on_table<'a>(states: impl IntoIterator<Item = &'a [f64]>) -> bool {
    let mut opened = false;
    for state in states {
        let on_table = table_margin(state.chunks_exact(3).map(|k| [k[0], k[1], k[2]])) >= 0.0;
        match hinge_from_closed(state) {
            Some(hinge) if on_table && hinge >= OPEN_DEG => opened = true,
            Some(hinge) if on_table && opened && hinge <= CLOSED_DEG => return true,
            _ => {}
        }
    }
    false
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot(sub(a, b), sub(a, b)).sqrt()
}

/// How far the keypoints lie inside the table top at the least (metres; negative when one is
/// off it: outside the footprint or below the top).
pub(crate) fn table_margin(keypoints: impl IntoIterator<Item = [f64; 3]>) -> f64 {
    let [[x0, x1], [y0, y1]] = TABLE_FOOTPRINT;
    keypoints
        .into_iter()
        .map(|k| {
            (k[0] - x0)
                .min(x1 - k[0])
                .min(k[1] - y0)
                .min(y1 - k[1])
                .min(k[2] - TABLE_TOP)
        })
        .fold(f64::INFINITY, f64::min)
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

    /// The notebook open by `hinge` degrees from closed on a table-top at height `z`: cover B
    /// flat, cover A turned about their shared spine (at y = 0).
    fn opened(hinge: f64, z: f64) -> Vec<f64> {
        let (s, c) = hinge.to_radians().sin_cos();
        // B from the spine towards +y; A along the direction `hinge` away from B's.
        let a: Vec<[f64; 3]> = [
            [0.0, 0.0],
            [0.2, 0.0],
            [0.2, 0.14],
            [0.0, 0.14],
            [0.1, 0.07],
        ]
        .iter()
        .map(|&[x, r]| [0.45 + x, r * c, z + 0.01 + r * s])
        .collect();
        let b = [
            [0.0, 0.0],
            [0.2, 0.0],
            [0.2, 0.14],
            [0.0, 0.14],
            [0.1, 0.07],
        ]
        .map(|[x, r]| [0.45 + x, r, z + 0.01]);
        a.iter().chain(&b).flatten().copied().collect()
    }

    #[test]
    fn the_hinge_is_read_from_the_keypoints_and_a_closing_on_the_table_is_told() {
        for hinge in [0.0, 15.0, 90.0, 179.0] {
            let read = hinge_from_closed(&opened(hinge, 0.3)).unwrap();
            assert!((read - hinge).abs() < 1e-6, "{hinge}: {read}");
        }
        assert_eq!(hinge_from_closed(&[0.0; 27]), None);
        let path = |hinges: &[f64], z: f64| -> Vec<Vec<f64>> {
            hinges.iter().map(|&h| opened(h, z)).collect()
        };
        let closes = |states: &[Vec<f64>]| closes_on_table(states.iter().map(Vec::as_slice));
        assert!(closes(&path(&[170.0, 120.0, 60.0, 10.0], 0.3)));
        // Opening, or closing only part-way, is not a closing; nor is one on the floor.
        assert!(!closes(&path(&[10.0, 60.0, 170.0], 0.3)));
        assert!(!closes(&path(&[170.0, 60.0, 20.0], 0.3)));
        assert!(!closes(&path(&[170.0, 10.0], 0.0)));
    }
}
