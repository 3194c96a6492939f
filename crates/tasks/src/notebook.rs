//! The notebook task (`assets/models/notebook.xml`): two rigid covers joined by a hinge lie
//! open on the floor; pick the notebook up by the middle of cover A's outer edge, lay it on
//! the table and close it, avoiding the obstacles, within 350 control steps.
//!
//! Control: 5 physics steps of 4 ms per 20 ms control step, |u| ≤ 2 cm. Each episode's seed
//! places the three box obstacles (0.08 × 0.08 × 0.24 m, any yaw) on the floor in
//! x ∈ [−0.45, 0.3], y ∈ [−0.45, 0.45], clear of the notebook, the table and one another
//! ([`Task::start`]; the plain test pairs' placement, which never stands between the notebook
//! and the table). The random policy's workspace is x ∈ [−0.45, 0.75], y ∈ [−0.45, 0.45],
//! z ∈ [0.005, 0.7].
//!
//! Collection starts ([`Task::reset`]) place the obstacles anew, anywhere on the floor in
//! front of the table (so that they can stand in the way, as in the obstacle pairs), then put
//! the notebook at a random pose on the floor or the table with a random hinge angle, so that
//! the random policy's data covers the table and the closed notebook (with the test pairs'
//! floor start alone, no state came within 27 cm of a test goal). They are drawn
//! independently of the test pairs' scripts and placements, as the paper's random-policy
//! setting requires.
//!
//! Success, besides the keypoint metric: the hinge within 15° of closed, every keypoint on the
//! table (above its top, inside its footprint), and the gripper never inside a solid.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_dynamics::{Model, PhysicsState, Simulator};
use subdiff_sdf::{Scene, Shape, SignedDistance};

use crate::error::{Result, TaskError};
use crate::pair::{ObstaclePose, TestPair};
use crate::placement::{TABLE_FOOTPRINT, TABLE_TOP, cross, dot, outward, sub, table_margin};
use crate::script::{Aabb, MAX_START_STEPS, Script, jitter};
use crate::task::{Check, Joint, Outcome, Surface, Task, load_model};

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
        // The floor, the table and the three obstacles.
        2 + OBSTACLES.len()
    }

    /// Every pair of one cover's five keypoints (each cover is rigid).
    fn rigid_pairs(&self) -> Vec<(usize, usize)> {
        let cover = |first: usize| {
            (first..first + 5).flat_map(move |i| (i + 1..first + 5).map(move |j| (i, j)))
        };
        cover(0).chain(cover(5)).collect()
    }

    /// The two covers' rectangles, each spanned by its four corner keypoints (k0–k3 and
    /// k5–k8, in order around; k4 and k9 are the centres).
    fn surface(&self) -> Surface {
        Surface {
            segments: Vec::new(),
            quads: vec![[0, 1, 2, 3], [5, 6, 7, 8]],
        }
    }

    /// The spine, through cover A's spine-side corners k0 and k1, with cover B staying put:
    /// turning A onto B closes the notebook, turning it away opens it flat.
    fn joint(&self, keypoints: &[f64]) -> Option<Joint> {
        if keypoints.len() != 30 {
            return None;
        }
        let k = |i: usize| [keypoints[3 * i], keypoints[3 * i + 1], keypoints[3 * i + 2]];
        let (k0, k1) = (k(0), k(1));
        let along = sub(k1, k0);
        let length = dot(along, along).sqrt();
        if length < 1e-9 {
            return None;
        }
        let axis = along.map(|x| x / length);
        let (a, b) = (outward(keypoints, 0), outward(keypoints, 5));
        // A's angle from B about the axis: turning by −ψ closes, by ±π − ψ opens flat.
        let psi = dot(axis, cross(b, a)).atan2(dot(a, b));
        let open = std::f64::consts::PI.copysign(psi) - psi;
        Some(Joint {
            centre: std::array::from_fn(|c| 0.5 * (k0[c] + k1[c])),
            axis,
            limits: [(-psi).min(open), (-psi).max(open)],
        })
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
                // Clear of the notebook and its lifting column, of the table and of the other
                // obstacles, with room for a gripper to pass.
                let near_table = p[0] > TABLE_FOOTPRINT[0][0] - 0.12;
                if !(near_notebook(p) || near_table || crowded(p, &placed)) {
                    break p;
                }
            };
            place_obstacle(&mut sim, name, spot, &mut rng, &mut placed)?;
        }
        Ok(sim)
    }

    /// A collection start drawn independently of the test pairs' pick-lay-close script: the
    /// notebook at rest at a random pose, lying on the table (half of the starts) or on the
    /// floor clear of the table and the obstacles, at a random yaw; cover A face up with the
    /// hinge at a random angle (half), or face down with cover B open or shut under it; the
    /// gripper holding cover A's grasp point. Then settled by simulation (a hinge left part-way
    /// falls open or shut).
    ///
    /// The obstacles first: each uniform in x ∈ [−0.45, 0.29], y ∈ [−0.45, 0.45] (its centre;
    /// up to the table's edge, the notebook's floor region included), any yaw, at least 0.2 m
    /// from the others' centres.
    fn reset(&self, seed: u64) -> Result<(PhysicsState, Scene)> {
        let mut sim = self.start(seed)?;
        let mut placement = ChaCha8Rng::seed_from_u64(seed ^ 0x0b57_ac1e_f100);
        let mut placed = Vec::new();
        for name in OBSTACLES {
            let spot = free_spot(&mut placement, FLOOR, &placed, |_| false)?;
            place_obstacle(&mut sim, name, spot, &mut placement, &mut placed)?;
        }
        let scene = sim.scene()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005e_ed0f_da7a);
        let on_table = rng.random_bool(0.5);
        let (surface, [[x0, x1], [y0, y1]]) = if on_table {
            (TABLE_TOP, [[0.38, 0.72], [-0.22, 0.22]])
        } else {
            (0.0, [[-0.3, 0.2], [-0.3, 0.3]])
        };
        let mut draws = 0;
        loop {
            let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            // Face down, cover B would fold into the surface: it lies open or shut under A.
            let face_down = rng.random_bool(0.5);
            let hinge = match face_down {
                false => rng.random_range(CLOSED..=0.0),
                true if rng.random_bool(0.5) => CLOSED,
                true => 0.0,
            };
            let lift = if face_down && hinge == CLOSED {
                2.0
            } else {
                0.0
            };
            let centre = [
                rng.random_range(x0..=x1),
                rng.random_range(y0..=y1),
                surface + (1.0 + lift) * COVER_HALF_THICKNESS,
            ];
            place_notebook(&mut sim, centre, yaw, face_down, hinge)?;
            if on_table || self.clear_of_solids(&sim, &scene) {
                break;
            }
            draws += 1;
            if draws == 1000 {
                return Err(TaskError::Script {
                    name: format!("collection start {seed}"),
                    problem: "no pose on the floor clear of the obstacles in 1000 draws".into(),
                });
            }
        }
        Script {
            waypoints: Vec::new(),
            settle: 25,
        }
        .play("collection start", &mut sim, MAX_START_STEPS)?;
        Ok((sim.state(), scene))
    }

    fn outcome(
        &self,
        sim: &Simulator,
        gripper_path: &[[f64; 3]],
        scene: &Scene,
    ) -> Option<Outcome> {
        let hinge = sim.joint_position("spine")?;
        let from_closed = (hinge - CLOSED).abs().to_degrees();
        let on_table = table_margin(sim.observe().keypoints.iter().copied());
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

    /// Fifty pairs by [`random_pair`]'s rules, seeds from 8000 (`random-i`).
    fn generate_statistics_pairs(&self) -> Result<Vec<TestPair>> {
        (0..50)
            .map(|i| random_pair(self, format!("random-{i}"), 8000 + 10 * i as u64))
            .collect()
    }

    /// Ten pairs by the 50 pairs' rules ([`random_pair`]) with seeds from 8600
    /// (`validation-i`), past the 50 pairs' last candidate (8509): for choosing settings.
    fn generate_validation_pairs(&self) -> Result<Vec<TestPair>> {
        (0..10)
            .map(|i| random_pair(self, format!("validation-{i}"), 8600 + 10 * i as u64))
            .collect()
    }

    /// Ten pairs by [`obstacle_pair`]'s rules (the test set: seeds from 3000; the validation
    /// set, five pairs: seeds from 3500).
    fn generate_obstacle_pairs(&self, validation: bool) -> Result<Vec<TestPair>> {
        let (count, first) = if validation { (5, 3500) } else { (10, 3000) };
        (0..count)
            .map(|i| obstacle_pair(self, i, first + 10 * i as u64))
            .collect()
    }

    /// Ten pairs: the notebook dragged a little on the floor (the start), then the scripted
    /// pick, lay and close (the goal), each jittered by the pair's seed.
    fn generate_pairs(&self) -> Result<Vec<TestPair>> {
        (0..10)
            .map(|i| {
                let seed = 2000 + i as u64;
                let mut rng = pair_stream(seed);
                let start = drag_script(&mut rng);
                let mut sim = self.start(seed)?;
                let name = format!("pick-lay-close-{i}");
                start.play(&name, &mut sim, MAX_START_STEPS)?;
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
                    obstacles: Vec::new(),
                })
            })
            .collect()
    }
}

/// Whether an obstacle centred at `p` (x, y) comes near the notebook's start on the floor
/// (|x| ≤ 0.14, |y| ≤ 0.1, and the drag towards −x) or its lifting column.
fn near_notebook(p: [f64; 2]) -> bool {
    p[0].abs() < 0.14 + 0.12 && p[1].abs() < 0.1 + 0.12
}

/// Whether a centre at `p` is within 0.2 m of one already `placed`.
fn crowded(p: [f64; 2], placed: &[[f64; 2]]) -> bool {
    placed
        .iter()
        .any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < 0.2)
}

/// The largest x of an obstacle's centre that keeps it off the table (its half-diagonal is
/// 0.057 m).
const OBSTACLE_MAX_X: f64 = TABLE_FOOTPRINT[0][0] - 0.06;

/// A centre uniform in the rectangle `x` × `y` (metres), not [`crowded`] and not
/// `excluded`; an error after 10,000 draws.
fn free_spot(
    rng: &mut ChaCha8Rng,
    [x, y]: [[f64; 2]; 2],
    placed: &[[f64; 2]],
    excluded: impl Fn([f64; 2]) -> bool,
) -> Result<[f64; 2]> {
    for _ in 0..10_000 {
        let p = [rng.random_range(x[0]..=x[1]), rng.random_range(y[0]..=y[1])];
        if !(crowded(p, placed) || excluded(p)) {
            return Ok(p);
        }
    }
    Err(TaskError::Script {
        name: "obstacle placement".into(),
        problem: format!("no free spot in x {x:?}, y {y:?} in 10,000 draws"),
    })
}

/// The floor in front of the table where an obstacle's centre may stand: x ∈ [−0.45,
/// [`OBSTACLE_MAX_X`]], y ∈ [−0.45, 0.45].
const FLOOR: [[f64; 2]; 2] = [[-0.45, OBSTACLE_MAX_X], [-0.45, 0.45]];

/// Stands the obstacle `name` on the floor at `spot` at a yaw drawn from `rng`, records the
/// spot in `placed`, and returns the pose.
fn place_obstacle(
    sim: &mut Simulator,
    name: &str,
    spot: [f64; 2],
    rng: &mut ChaCha8Rng,
    placed: &mut Vec<[f64; 2]>,
) -> Result<ObstaclePose> {
    placed.push(spot);
    let yaw: f64 = rng.random_range(0.0..std::f64::consts::PI);
    let pose = ObstaclePose {
        body: name.to_string(),
        position: [spot[0], spot[1], 0.12],
        orientation: [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()],
    };
    sim.set_mocap_pose(name, pose.position, pose.orientation)?;
    Ok(pose)
}

/// The obstacle pairs' rules, written before any method ran on them. Candidate k of pair i
/// (seed s = the set's first seed + 10 i + k, k = 0, 1, …):
/// - obstacles: two in the way between the notebook and the table, centres in
///   x ∈ [0.2, 0.29] and y ∈ [−0.17, −0.1] for one, y ∈ [0.1, 0.17] for the other (a wall
///   across the straight way, its gap narrower than the notebook), then one anywhere on the
///   floor in front of the table ([`FLOOR`]) clear of the notebook's start; every yaw
///   uniform; centres at least 0.2 m apart;
/// - the start: the plain pairs' drag (the notebook pulled a little towards −x);
/// - the goal: the plain pairs' pick, lay and close, which lifts the notebook straight up to
///   0.65 m before carrying it over (the obstacles are 0.24 m tall);
/// - kept if, along both scripts, the gripper stays at least 3 cm from every solid but the
///   floor and the table and no keypoint enters an obstacle, and the goal passes the task's
///   success checks; else candidate k + 1.
fn obstacle_pair(task: &NotebookTask, i: usize, first_seed: u64) -> Result<TestPair> {
    for k in 0..10 {
        let seed = first_seed + k;
        let mut rng = pair_stream(seed);
        let mut sim = task.start(seed)?;
        let mut placed = Vec::new();
        let mut obstacles = Vec::new();
        for (n, name) in OBSTACLES.into_iter().enumerate() {
            let spot = match n {
                0 => free_spot(&mut rng, [[0.2, 0.29], [-0.17, -0.1]], &placed, |_| false)?,
                1 => free_spot(&mut rng, [[0.2, 0.29], [0.1, 0.17]], &placed, |_| false)?,
                _ => free_spot(&mut rng, FLOOR, &placed, near_notebook)?,
            };
            obstacles.push(place_obstacle(&mut sim, name, spot, &mut rng, &mut placed)?);
        }
        // The obstacles alone: the boxes standing at the placed spots.
        let at_spot = |shape: &&Shape| {
            matches!(shape, Shape::Box { pose, .. }
                if placed.iter().any(|p| p[0] == pose.position[0] && p[1] == pose.position[1]))
        };
        let scene = sim.scene()?;
        let shapes: Vec<Shape> = scene.shapes().iter().filter(at_spot).cloned().collect();
        let obstacle_scene = match Scene::new(shapes) {
            Ok(found) if found.shapes().len() == OBSTACLES.len() => found,
            _ => {
                return Err(TaskError::Script {
                    name: format!("obstacles-{i}"),
                    problem: "the placed obstacles are not among the scene's solids".into(),
                });
            }
        };
        let name = format!("obstacles-{i}");
        let start = drag_script(&mut rng);
        let mut clear = true;
        let mut path = Vec::new();
        let mut watch = |sim: &Simulator| {
            let observed = sim.observe();
            path.push(observed.gripper);
            clear &= obstacle_scene.distance(observed.gripper) >= 0.03
                && observed
                    .keypoints
                    .iter()
                    .all(|&k| obstacle_scene.distance(k) >= 0.0);
        };
        start.play_watching(&name, &mut sim, MAX_START_STEPS, &mut watch)?;
        let goal_script = Script {
            waypoints: pick_lay_close(sim.observe().gripper, &mut rng),
            settle: 25,
        };
        goal_script.play_watching(&name, &mut sim, task.episode_limit(), &mut watch)?;
        let success = task
            .outcome(&sim, &path, &scene)
            .is_some_and(|o| o.success());
        if clear && success {
            return Ok(TestPair {
                name,
                seed,
                start,
                goal_script,
                goal: sim.observe().stacked_keypoints(),
                obstacles,
            });
        }
    }
    Err(TaskError::Script {
        name: format!("obstacles-{i}"),
        problem: "no candidate in 10 kept clear of the obstacles".into(),
    })
}

impl NotebookTask {
    /// Whether both covers of the notebook in `sim` lie inside the workspace's x–y extent and at
    /// least 2 cm from every solid of `scene` but the floor.
    fn clear_of_solids(&self, sim: &Simulator, scene: &Scene) -> bool {
        let solids = scene
            .shapes()
            .iter()
            .filter(|s| !matches!(s, Shape::Plane { .. }));
        let area = self.workspace();
        cover_points(&sim.observe().keypoints).all(|p| {
            (0..2).all(|c| (area.min[c]..=area.max[c]).contains(&p[c]))
                && solids.clone().all(|s| s.distance(p) >= 0.02)
        })
    }
}

/// Half the thickness of a cover, metres.
const COVER_HALF_THICKNESS: f64 = 0.004;
/// Half the length of a cover across the spine, metres: its grasp point (the connect
/// equality's anchor) lies this far from its centre, away from the spine.
const COVER_HALF_LENGTH: f64 = 0.07;

/// Puts cover A's centre at `centre`, turned by `yaw` about z and, if `face_down`, flipped
/// over about its own x axis (outer edge to spine), the hinge at `hinge` and the gripper at
/// cover A's grasp point (the middle of its outer edge, on that axis), all at rest.
fn place_notebook(
    sim: &mut Simulator,
    centre: [f64; 3],
    yaw: f64,
    face_down: bool,
    hinge: f64,
) -> Result<()> {
    let (c, s) = ((yaw / 2.0).cos(), (yaw / 2.0).sin());
    // The yaw alone, or the yaw after a half turn about x.
    let quaternion = if face_down {
        [0.0, c, s, 0.0]
    } else {
        [c, 0.0, 0.0, s]
    };
    sim.set_free_joint("notebook", centre, quaternion)?;
    sim.set_joint_position("spine", hinge)?;
    let grasp = [
        centre[0] - COVER_HALF_LENGTH * yaw.cos(),
        centre[1] - COVER_HALF_LENGTH * yaw.sin(),
        centre[2],
    ];
    sim.place_gripper(grasp)?;
    Ok(())
}

/// A 4 × 4 grid of points on each cover, spanned by its four corner keypoints.
fn cover_points(keypoints: &[[f64; 3]]) -> impl Iterator<Item = [f64; 3]> + '_ {
    let lerp = |a: [f64; 3], b: [f64; 3], t: f64| std::array::from_fn(|c| a[c] + t * (b[c] - a[c]));
    [0, 5].into_iter().flat_map(move |first| {
        let [a, b, c, d] = std::array::from_fn(|i| keypoints[first + i]);
        (0..16).map(move |i| {
            let (s, t) = ((i % 4) as f64 / 3.0, (i / 4) as f64 / 3.0);
            lerp(lerp(a, b, s), lerp(d, c, s), t)
        })
    })
}

/// A start script: the notebook dragged by up to 8 cm on the floor, then left to rest.
fn drag_script(rng: &mut ChaCha8Rng) -> Script {
    drag_within(0.08, rng)
}

/// A start script: the notebook dragged towards −x by up to `reach` in x and y, then left to
/// rest.
fn drag_within(reach: f64, rng: &mut ChaCha8Rng) -> Script {
    let drag = [
        -0.14 + rng.random_range(-reach..=reach),
        rng.random_range(-reach..=reach),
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
    let laying = Laying {
        dx,
        dy,
        carry: 0.65,
        jittered: 1,
    };
    lay_and_close(grip, &laying, rng)
}

/// Where and how a goal script lays the notebook on the table.
struct Laying {
    /// The spine's offset from (0.58, 0), metres.
    dx: f64,
    dy: f64,
    /// The height it is carried over at, metres.
    carry: f64,
    /// How many of the lay's and the close's 8 waypoints are jittered (by up to 1 cm in x, y).
    jittered: usize,
}

/// [`pick_lay_close`]'s waypoints for `laying`.
fn lay_and_close(grip: [f64; 3], laying: &Laying, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    let place = |x: f64, z: f64| [x + laying.dx, laying.dy, z];
    let mut waypoints = vec![[grip[0], grip[1], laying.carry], place(0.72, laying.carry)];
    let lay_close = [
        place(0.72, 0.58),
        place(0.6, 0.45),
        place(0.5, 0.36),
        place(0.44, 0.315),
        place(0.48, 0.42),
        place(0.58, 0.46),
        place(0.68, 0.42),
        place(0.72, 0.33),
    ];
    waypoints.extend(jitter(&lay_close[..laying.jittered], 0.01, rng));
    waypoints.extend(&lay_close[laying.jittered..]);
    waypoints
}

/// The random pairs' rules (`notebook-50.toml`, seeds from 8000; `notebook-validation.toml`,
/// from 8600), written before any method ran on them. Candidate k of the pair whose seeds start
/// at `first` (seed s = `first` + k, k = 0, 1, …, at most 20):
/// - the obstacles: the seed's placement, as the plain pairs' ([`Task::start`]);
/// - the start: a drag on the floor to (−0.14 + a, b, 0.01), a and b uniform in ±0.12 m (the
///   plain pairs': ±0.08), then 25 steps at rest;
/// - the goal: the plain pairs' pick, lay and close, the spine laid at x = 0.58 + dx, y = dy
///   with dx uniform in [−0.06, 0.04] m and dy in [−0.14, 0.14] (the plain pairs': [−0.04,
///   0.02] and [−0.08, 0.08]), carried over at a height uniform in [0.55, 0.7] m (0.65), every
///   waypoint of the lay and the close jittered by up to 1 cm (the plain pairs': the first);
/// - kept if the goal passes the task's three success checks and its start-to-goal distance
///   (stacked) lies in the plain pairs' range, 205 to 252 cm (205.8 to 251.7, rounded
///   outward); else candidate k + 1.
fn random_pair(task: &NotebookTask, name: String, first: u64) -> Result<TestPair> {
    for k in 0..20 {
        let seed = first + k;
        let mut rng = pair_stream(seed);
        let mut sim = task.start(seed)?;
        let start = drag_within(0.12, &mut rng);
        start.play(&name, &mut sim, MAX_START_STEPS)?;
        let before = sim.observe().stacked_keypoints();
        let laying = Laying {
            dx: rng.random_range(-0.06..=0.04),
            dy: rng.random_range(-0.14..=0.14),
            carry: rng.random_range(0.55..=0.7),
            jittered: 8,
        };
        let goal_script = Script {
            waypoints: lay_and_close(sim.observe().gripper, &laying, &mut rng),
            settle: 25,
        };
        let mut path = vec![sim.observe().gripper];
        let mut watch = |sim: &Simulator| path.push(sim.observe().gripper);
        if goal_script
            .play_watching(&name, &mut sim, task.episode_limit(), &mut watch)
            .is_err()
        {
            continue; // too long, or diverged
        }
        let goal = sim.observe().stacked_keypoints();
        let success = task
            .outcome(&sim, &path, &sim.scene()?)
            .is_some_and(|o| o.success());
        let distance = crate::metric::distance_cm(&before, &goal);
        if success && (205.0..=252.0).contains(&distance) {
            return Ok(TestPair {
                name,
                seed,
                start,
                goal_script,
                goal,
                obstacles: Vec::new(),
            });
        }
    }
    Err(TaskError::Script {
        name,
        problem: "no candidate in 20 passed the success checks at the authored distances".into(),
    })
}

/// The stream a generated pair's scripts and placements are drawn from, for its seed.
fn pair_stream(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed.wrapping_mul(104_729))
}
