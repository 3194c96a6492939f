//! The notebook task (`assets/models/notebook.xml`): two rigid covers joined by a hinge lie
//! open on the floor; pick the notebook up by the middle of cover A's outer edge, lay it on
//! the table and close it, avoiding the obstacles, within 350 control steps.
//!
//! Control: 5 physics steps of 4 ms per 20 ms control step, |u| ≤ 2 cm. Each episode's seed
//! places the three box obstacles (0.08 × 0.08 × 0.24 m, any yaw) on the floor in
//! x ∈ [−0.45, 0.3], y ∈ [−0.45, 0.45], clear of the notebook, the table and one another.
//! The random policy's workspace is x ∈ [−0.45, 0.75], y ∈ [−0.45, 0.45], z ∈ [0.005, 0.7].
//!
//! Collection starts ([`Task::reset`]) vary: open on the floor, laid open on the table, or part
//! of the way to closed, so that the random policy's data covers the table and the closed
//! notebook (with floor starts alone, no state came within 27 cm of a test goal).
//!
//! Success, besides the keypoint metric: the hinge within 15° of closed, every keypoint on the
//! table (above its top, inside its footprint), and the gripper never inside a solid.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_dynamics::{Model, PhysicsState, Simulator};
use subdiff_sdf::{Scene, SignedDistance};

use crate::error::Result;
use crate::script::{Script, jitter};
use crate::task::{Aabb, Check, Outcome, Task, load_model};
use crate::testset::TestPair;

/// The table's top, metres.
pub const TABLE_TOP: f64 = 0.3;
/// The table's footprint: x range, then y range, metres.
pub const TABLE_FOOTPRINT: [[f64; 2]; 2] = [[0.35, 0.75], [-0.25, 0.25]];
const OBSTACLES: [&str; 3] = ["obstacle0", "obstacle1", "obstacle2"];
/// Hinge angle of the closed notebook, radians.
const CLOSED: f64 = -std::f64::consts::PI;

/// The notebook task.
pub struct NotebookTask {
    model: Model,
}

impl NotebookTask {
    /// Loads `assets/models/notebook.xml`.
    pub fn new() -> Result<Self> {
        let model = load_model("notebook.xml")?;
        Ok(Self { model })
    }
}

impl Task for NotebookTask {
    fn name(&self) -> &'static str {
        "notebook"
    }

    fn model(&self) -> &Model {
        &self.model
    }

    fn episode_limit(&self) -> usize {
        350
    }

    fn max_obstacles(&self) -> usize {
        // The table and the three obstacles.
        1 + OBSTACLES.len()
    }

    /// Every pair of one cover's five keypoints (each cover is rigid).
    fn rigid_pairs(&self) -> Vec<(usize, usize)> {
        let cover = |first: usize| {
            (first..first + 5).flat_map(move |i| (i + 1..first + 5).map(move |j| (i, j)))
        };
        cover(0).chain(cover(5)).collect()
    }

    fn workspace(&self) -> Aabb {
        Aabb {
            min: [-0.45, -0.45, 0.005],
            max: [0.75, 0.45, 0.7],
        }
    }

    fn start(&self, seed: u64) -> Result<Simulator> {
        let mut sim = Simulator::new(&self.model)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut placed: Vec<[f64; 2]> = Vec::new();
        for name in OBSTACLES {
            let spot = loop {
                let p: [f64; 2] = [
                    rng.random_range(-0.45..=0.3),
                    rng.random_range(-0.45..=0.45),
                ];
                // Clear of the notebook (|x| ≤ 0.14, |y| ≤ 0.1) and its lifting column, of the
                // table and of the other obstacles, with room for a gripper to pass.
                let near_notebook = p[0].abs() < 0.14 + 0.12 && p[1].abs() < 0.1 + 0.12;
                let near_table = p[0] > TABLE_FOOTPRINT[0][0] - 0.12;
                let crowded = placed
                    .iter()
                    .any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < 0.2);
                if !(near_notebook || near_table || crowded) {
                    break p;
                }
            };
            placed.push(spot);
            let yaw: f64 = rng.random_range(0.0..std::f64::consts::PI);
            sim.set_mocap_pose(
                name,
                [spot[0], spot[1], 0.12],
                [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()],
            )?;
        }
        Ok(sim)
    }

    /// A collection start: a third of episodes begin open on the floor (dragged a little), a
    /// third with the notebook already laid open on the table, a third part of the way to
    /// closed, so that the random policy's data reaches the table and the closed notebook.
    fn reset(&self, seed: u64) -> Result<(PhysicsState, Scene)> {
        let mut sim = self.start(seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005e_ed0f_da7a);
        drag_script(&mut rng).play("collection start", &mut sim, usize::MAX)?;
        let mode = rng.random_range(0..3);
        if mode > 0 {
            let waypoints = pick_lay_close(sim.observe().gripper, &mut rng);
            let keep = if mode == 1 {
                6
            } else {
                rng.random_range(7..=10)
            };
            let script = Script {
                waypoints: waypoints[..keep].to_vec(),
                settle: 10,
            };
            script.play("collection start", &mut sim, usize::MAX)?;
        }
        Ok((sim.state(), sim.scene()?))
    }

    fn outcome(
        &self,
        sim: &Simulator,
        gripper_path: &[[f64; 3]],
        scene: &Scene,
    ) -> Option<Outcome> {
        let hinge = sim.joint_position("spine")?;
        let from_closed = (hinge - CLOSED).abs().to_degrees();
        let [[x0, x1], [y0, y1]] = TABLE_FOOTPRINT;
        let on_table = sim
            .observe()
            .keypoints
            .iter()
            .map(|k| {
                (k[0] - x0)
                    .min(x1 - k[0])
                    .min(k[1] - y0)
                    .min(y1 - k[1])
                    .min(k[2] - TABLE_TOP)
            })
            .fold(f64::INFINITY, f64::min);
        let clearance = gripper_path
            .iter()
            .map(|&p| scene.distance(p))
            .fold(f64::INFINITY, f64::min);
        Some(Outcome {
            checks: vec![
                Check {
                    name: "hinge from closed (deg)".into(),
                    value: from_closed,
                    passed: from_closed <= 15.0,
                },
                Check {
                    name: "keypoints inside the table top (m)".into(),
                    value: on_table,
                    passed: on_table >= 0.0,
                },
                Check {
                    name: "gripper clearance to solids (m)".into(),
                    value: clearance,
                    passed: clearance >= 0.0,
                },
            ],
        })
    }

    /// Ten pairs: the notebook dragged a little on the floor (the start), then the scripted
    /// pick, lay and close (the goal), each jittered by the pair's seed.
    fn generate_pairs(&self) -> Result<Vec<TestPair>> {
        (0..10)
            .map(|i| {
                let seed = 2000 + i as u64;
                let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(104_729));
                let start = drag_script(&mut rng);
                let mut sim = self.start(seed)?;
                let name = format!("pick-lay-close-{i}");
                start.play(&name, &mut sim, usize::MAX)?;
                let grip = sim.observe().gripper;
                let waypoints = pick_lay_close(grip, &mut rng);
                let goal_script = Script {
                    waypoints,
                    settle: 25,
                };
                goal_script.play(&name, &mut sim, self.episode_limit())?;
                Ok(TestPair {
                    name,
                    seed,
                    start,
                    goal_script,
                    goal: sim.observe().stacked_keypoints(),
                })
            })
            .collect()
    }
}

/// A start script: the notebook dragged by up to 8 cm on the floor, then left to rest.
fn drag_script(rng: &mut ChaCha8Rng) -> Script {
    let drag = [
        -0.14 + rng.random_range(-0.08..=0.08),
        rng.random_range(-0.08..=0.08),
        0.01,
    ];
    Script {
        waypoints: vec![drag],
        settle: 25,
    }
}

/// The gripper's way from `grip` (holding the notebook open on the floor) to a closed notebook
/// on the table: carry it high over the table (2 waypoints), lay it open with its spine near
/// x = 0.58 + dx, y = dy (4), lift cover A over the spine onto B (4).
fn pick_lay_close(grip: [f64; 3], rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    let (dx, dy) = (
        rng.random_range(-0.04..=0.02),
        rng.random_range(-0.08..=0.08),
    );
    let place = |x: f64, z: f64| [x + dx, dy, z];
    let carry = [[grip[0], grip[1], 0.65], place(0.72, 0.65)];
    let lay = [
        place(0.72, 0.58),
        place(0.6, 0.45),
        place(0.5, 0.36),
        place(0.44, 0.315),
    ];
    let close = [
        place(0.48, 0.42),
        place(0.58, 0.46),
        place(0.68, 0.42),
        place(0.72, 0.33),
    ];
    let mut waypoints = carry.to_vec();
    waypoints.extend(jitter(&lay[..1], 0.01, rng));
    waypoints.extend(&lay[1..]);
    waypoints.extend(close);
    waypoints
}
