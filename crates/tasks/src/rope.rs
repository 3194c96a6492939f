//! The rope task (`assets/models/rope.xml`): a 10-link rope on a table, one end tied to the
//! world at the origin, the other held by the gripper; reshape it into a goal shape within
//! 200 control steps.
//!
//! Control: 5 physics steps of 4 ms per 20 ms control step, |u| ≤ 2 cm. The gripper's
//! workspace is the box x ∈ [−0.45, 0.5], y ∈ [−0.45, 0.45], z ∈ [0.01, 0.06] m, within the
//! rope's reach (0.5 m, less 2 cm) of the anchor.
//!
//! The test pairs come from authored gripper paths (a loop, an S, a hook, …) jittered by each
//! pair's seed and played in the simulator: the goal is wherever the rope comes to rest.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_dynamics::{Model, Simulator};

use crate::error::Result;
use crate::pair::TestPair;
use crate::script::{Aabb, MAX_START_STEPS, Script, jitter};
use crate::task::{Surface, Task, load_model};

/// The rope's length, metres: no gripper target lies farther than this from the anchor.
pub const ROPE_LENGTH: f64 = 0.5;
/// Height of the gripper (and of the rope's axis) above the table, metres.
const HEIGHT: f64 = 0.01;

/// The rope task.
pub struct RopeTask {
    model: Model,
}

impl RopeTask {
    /// Loads `assets/models/rope.xml`.
    pub fn new() -> Result<Self> {
        let model = load_model("rope.xml")?;
        Ok(Self { model })
    }
}

impl Task for RopeTask {
    fn name(&self) -> &'static str {
        "rope"
    }

    fn model(&self) -> &Model {
        &self.model
    }

    fn episode_limit(&self) -> usize {
        200
    }

    /// Consecutive keypoints, one link (5 cm) apart.
    fn rigid_pairs(&self) -> Vec<(usize, usize)> {
        self.surface()
            .segments
            .iter()
            .map(|&[a, b]| (a, b))
            .collect()
    }

    /// The links: segments between consecutive keypoints.
    fn surface(&self) -> Surface {
        Surface {
            segments: (1..self.model.num_keypoints())
                .map(|i| [i - 1, i])
                .collect(),
            quads: Vec::new(),
        }
    }

    fn max_obstacles(&self) -> usize {
        // The table top.
        1
    }

    fn workspace(&self) -> Aabb {
        Aabb {
            min: [-0.45, -0.45, HEIGHT],
            max: [ROPE_LENGTH, 0.45, 0.06],
        }
    }

    fn accepts_target(&self, point: [f64; 3]) -> bool {
        // Within reach of the anchor, with 2 cm to spare: the rope cannot stretch.
        point.iter().map(|c| c * c).sum::<f64>().sqrt() <= ROPE_LENGTH - 0.02
    }

    fn start(&self, _seed: u64) -> Result<Simulator> {
        Ok(Simulator::new(&self.model)?)
    }

    /// The ten pairs, from their authored paths and seeds.
    fn generate_pairs(&self) -> Result<Vec<TestPair>> {
        DESIGNS
            .iter()
            .enumerate()
            .map(|(i, design)| {
                let seed = 1000 + i as u64;
                let start = script(design.start, seed, 15);
                let goal_script = script(design.goal, seed.wrapping_mul(7919), 20);
                let mut sim = Simulator::new(&self.model)?;
                start.play(design.name, &mut sim, MAX_START_STEPS)?;
                goal_script.play(design.name, &mut sim, self.episode_limit())?;
                Ok(TestPair {
                    name: design.name.to_string(),
                    seed,
                    start,
                    goal_script,
                    goal: sim.observe().stacked_keypoints(),
                    obstacles: Vec::new(),
                })
            })
            .collect()
    }

    /// Ten pairs by the rules of [`validation_pair`]: random gripper paths, not the authored
    /// shapes of the test pairs.
    fn generate_validation_pairs(&self) -> Result<Vec<TestPair>> {
        (0..10).map(|i| validation_pair(self, i)).collect()
    }

    /// Fifty pairs by the rules of [`statistics_pair`].
    fn generate_statistics_pairs(&self) -> Result<Vec<TestPair>> {
        (0..50).map(|i| statistics_pair(self, i)).collect()
    }
}

/// The validation pairs' rules, fixed before any method ran on them: pair i (seed 5000 + i)
/// starts from the model's initial state moved by a start script of 2 waypoints, then its
/// goal script of 4 waypoints; every waypoint is drawn uniformly from the gripper's workspace
/// box at table height, kept only within the rope's reach of the anchor (less 2 cm) and at
/// least 10 cm from the waypoint before it (the first from the gripper's position); the start
/// settles for 15 steps, the goal for 20; a pair whose goal script is longer than the episode
/// limit, whose simulation diverges, or whose goal comes to rest within 30 cm (stacked) of the
/// start, is drawn again (both scripts) from the same stream.
fn validation_pair(task: &RopeTask, i: usize) -> Result<TestPair> {
    let rules = RandomPairs {
        start_waypoints: |_| 2,
        goal_waypoints: |_| 4,
        distance_cm: 30.0..=f64::INFINITY,
        goal_steps: task.episode_limit(),
    };
    random_pair(task, &format!("validation-{i}"), 5000 + i as u64, &rules)
}

/// The statistics pairs' rules (`rope-50.toml`), fixed before any method ran on them: pair i
/// (seed 7000 + i) starts from the model's initial state moved by a start script of 0 or 1
/// waypoint (even odds), then its goal script of 3 to 7 waypoints (uniform): as many as the
/// authored designs have. Waypoints, settling and redraws as the validation pairs'
/// ([`validation_pair`]), but a pair is kept only if its start-to-goal distance (stacked) lies
/// in the authored pairs' range, 59 to 163 cm (59.1 to 162.2, rounded outward), and its goal
/// script takes at most 100 control steps (the authored ones take 52 to 82; half the episode
/// limit, so that a planner has the time the authored pairs give it).
fn statistics_pair(task: &RopeTask, i: usize) -> Result<TestPair> {
    let rules = RandomPairs {
        start_waypoints: |rng| rng.random_range(0..=1),
        goal_waypoints: |rng| rng.random_range(3..=7),
        distance_cm: 59.0..=163.0,
        goal_steps: 100,
    };
    random_pair(task, &format!("random-{i}"), 7000 + i as u64, &rules)
}

/// Rules of a set of random rope pairs: how many waypoints each script has, the start-to-goal
/// distances kept, and the most control steps the goal script may take.
struct RandomPairs {
    start_waypoints: fn(&mut ChaCha8Rng) -> usize,
    goal_waypoints: fn(&mut ChaCha8Rng) -> usize,
    distance_cm: std::ops::RangeInclusive<f64>,
    goal_steps: usize,
}

/// A pair by `rules` from `seed`'s stream (see [`validation_pair`]).
fn random_pair(task: &RopeTask, name: &str, seed: u64, rules: &RandomPairs) -> Result<TestPair> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let box_ = task.workspace();
    let draw = |rng: &mut ChaCha8Rng, from: [f64; 3], count: usize| -> Vec<[f64; 3]> {
        let mut at = from;
        let mut waypoints = Vec::with_capacity(count);
        while waypoints.len() < count {
            let p = [
                rng.random_range(box_.min[0]..=box_.max[0]),
                rng.random_range(box_.min[1]..=box_.max[1]),
                HEIGHT,
            ];
            let step = ((p[0] - at[0]).powi(2) + (p[1] - at[1]).powi(2)).sqrt();
            if task.accepts_target(p) && step >= 0.1 {
                waypoints.push(p);
                at = p;
            }
        }
        waypoints
    };
    let initial = Simulator::new(&task.model)?.observe().gripper;
    loop {
        let count = (rules.start_waypoints)(&mut rng);
        let start = Script {
            waypoints: draw(&mut rng, initial, count),
            settle: 15,
        };
        let from = start.waypoints.last().copied().unwrap_or(initial);
        let count = (rules.goal_waypoints)(&mut rng);
        let goal_script = Script {
            waypoints: draw(&mut rng, from, count),
            settle: 20,
        };
        let mut sim = Simulator::new(&task.model)?;
        if start.play(name, &mut sim, MAX_START_STEPS).is_err() {
            continue; // diverged
        }
        let before = sim.observe().stacked_keypoints();
        if goal_script.play(name, &mut sim, rules.goal_steps).is_err() {
            continue; // too long, or diverged
        }
        let goal = sim.observe().stacked_keypoints();
        if !rules
            .distance_cm
            .contains(&crate::metric::distance_cm(&before, &goal))
        {
            continue;
        }
        return Ok(TestPair {
            name: name.to_string(),
            seed,
            start,
            goal_script,
            goal,
            obstacles: Vec::new(),
        });
    }
}

/// An authored pair: gripper paths (x, y on the table) to the start and to the goal.
struct Design {
    name: &'static str,
    start: &'static [[f64; 2]],
    goal: &'static [[f64; 2]],
}

const DESIGNS: [Design; 10] = [
    Design {
        name: "circle",
        start: &[],
        goal: &[
            [0.3, 0.2],
            [0.12, 0.24],
            [0.0, 0.16],
            [-0.04, 0.06],
            [0.0, -0.03],
            [0.07, -0.05],
        ],
    },
    Design {
        name: "s-shape",
        start: &[],
        goal: &[
            [0.08, 0.02],
            [0.16, 0.08],
            [0.1, 0.16],
            [0.0, 0.19],
            [-0.05, 0.26],
            [0.0, 0.33],
            [0.1, 0.35],
        ],
    },
    Design {
        name: "hairpin",
        start: &[],
        goal: &[[0.35, 0.12], [0.1, 0.1], [-0.05, 0.08]],
    },
    Design {
        name: "hook",
        start: &[],
        goal: &[[0.35, 0.0], [0.3, 0.25], [0.15, 0.3], [0.08, 0.2]],
    },
    Design {
        name: "zigzag",
        start: &[],
        goal: &[[0.2, 0.15], [0.3, -0.05], [0.2, -0.15], [0.35, -0.25]],
    },
    Design {
        name: "circle-from-arc",
        start: &[[0.3, -0.35]],
        goal: &[
            [0.0, -0.3],
            [-0.15, -0.15],
            [-0.1, 0.05],
            [0.05, 0.06],
            [0.08, -0.02],
        ],
    },
    Design {
        name: "fold-south",
        start: &[[-0.35, 0.3]],
        goal: &[
            [-0.05, 0.03],
            [-0.14, -0.04],
            [-0.1, -0.13],
            [0.0, -0.17],
            [0.05, -0.25],
            [0.0, -0.32],
            [-0.1, -0.35],
        ],
    },
    Design {
        name: "swing-over",
        start: &[[0.35, 0.35]],
        goal: &[[-0.15, 0.4], [-0.4, 0.15], [-0.45, -0.1]],
    },
    Design {
        name: "spiral",
        start: &[[0.4, -0.25]],
        goal: &[
            [0.2, -0.3],
            [-0.05, -0.2],
            [-0.1, 0.05],
            [0.05, 0.15],
            [0.15, 0.05],
            [0.1, -0.05],
        ],
    },
    Design {
        name: "u-turn",
        start: &[[0.0, 0.45]],
        goal: &[[0.3, 0.35], [0.4, 0.1], [0.3, -0.15], [0.1, -0.2]],
    },
];

/// A design's path as a script: at the table height, each waypoint jittered by up to 1.5 cm
/// from the seed's stream, then `settle` steps at rest.
fn script(path: &[[f64; 2]], seed: u64, settle: usize) -> Script {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let waypoints: Vec<[f64; 3]> = path.iter().map(|&[x, y]| [x, y, HEIGHT]).collect();
    Script {
        waypoints: jitter(&waypoints, 0.015, &mut rng),
        settle,
    }
}
