//! The `Task` trait: what a manipulation task gives the planners and the harness.

use std::path::PathBuf;

use subdiff_dynamics::{ControlConfig, Fit, Model, PhysicsState, Simulator};
use subdiff_sdf::Scene;

use crate::error::{Result, TaskError};
use crate::pair::TestPair;
use crate::script::{Aabb, MAX_START_STEPS};

/// The assets folder: `SUBDIFF_ASSETS` if set, else the repository's `assets/`.
pub fn assets_dir() -> PathBuf {
    std::env::var_os("SUBDIFF_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets")))
}

/// Loads `assets/models/<file>` with the tasks' control: 5 physics steps per control step (the
/// models' 4 ms timestep: 20 ms) and |u| ≤ 2 cm.
pub(crate) fn load_model(file: &str) -> Result<Model> {
    let control = ControlConfig {
        substeps: 5,
        max_delta: 0.02,
    };
    Ok(Model::from_xml_path(
        assets_dir().join("models").join(file),
        control,
    )?)
}

/// How an object's keypoints span its surface (for point clouds built from keypoints, as the
/// scene-conditioned diffuser's local feature does): segments between two keypoints, and
/// quadrilaterals of four, corners in order around each.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Surface {
    /// Keypoint pairs (indices).
    pub segments: Vec<[usize; 2]>,
    /// Keypoint quadruples.
    pub quads: Vec<[usize; 4]>,
}

/// A joint of the object as it is now: its axis, and how far the held part can turn about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    /// A point on the axis, metres.
    pub centre: [f64; 3],
    /// The axis' unit direction.
    pub axis: [f64; 3],
    /// The turns about `axis` (radians, right-handed) that take the held part from where it
    /// is to the joint's two limits, the smaller first.
    pub limits: [f64; 2],
}

/// One success check of an episode: what was measured and whether it passed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Check {
    /// What is checked, with its unit (for example `hinge from closed (deg)`).
    pub name: String,
    /// The measured value.
    pub value: f64,
    /// Whether it passed.
    pub passed: bool,
}

/// The task-specific success of an episode: every check must pass.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Outcome {
    /// The checks.
    pub checks: Vec<Check>,
}

impl Outcome {
    /// Whether every check passed.
    pub fn success(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }
}

/// An episode ready to run: the start, the goal and the scene.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The pair's name.
    pub name: String,
    /// The seed of the episode (planners derive their streams from it).
    pub seed: u64,
    /// The full physics state to start from.
    pub start: PhysicsState,
    /// The goal keypoints, K × 3 values, metres.
    pub goal: Vec<f64>,
    /// The scene's solids, for the collision term.
    pub scene: Scene,
    /// The task's episode limit, control steps (what a planner that spreads its chain over the
    /// episode's time reads).
    pub limit: usize,
    /// The object states (K × 3 values) the pair's goal script passes through, one per
    /// control step from the start to the goal; empty when not known. Only the oracle rows
    /// read it.
    pub goal_path: Vec<Vec<f64>>,
}

/// A manipulation task.
pub trait Task: Send + Sync {
    /// Its name (`rope`, `notebook`).
    fn name(&self) -> &'static str;

    /// The MuJoCo model, with the task's control configuration.
    fn model(&self) -> &Model;

    /// The episode limit in control steps (the paper: 200 for the rope, 350 for the notebook).
    fn episode_limit(&self) -> usize;

    /// The most solids an episode's scene holds, planes included (rows of the dataset's
    /// `obstacles`).
    fn max_obstacles(&self) -> usize;

    /// Pairs of keypoints (indices) whose distance the object's own geometry fixes: for a
    /// subgoal, how far these distances are from the model's is how unlike the object it is
    /// ([`crate::metric::shape_error`]).
    fn rigid_pairs(&self) -> Vec<(usize, usize)>;

    /// How the object's keypoints span its surface.
    fn surface(&self) -> Surface;

    /// The box in which the random policy samples gripper targets.
    fn workspace(&self) -> Aabb;

    /// The box a test pair's scripts must keep their waypoints in: the workspace grown by
    /// [`REACH_MARGIN`](crate::script::REACH_MARGIN) on every side.
    fn script_reach(&self) -> Aabb {
        let Aabb { min, max } = self.workspace();
        let margin = crate::script::REACH_MARGIN;
        Aabb {
            min: min.map(|x| x - margin),
            max: max.map(|x| x + margin),
        }
    }

    /// Whether the random policy may send the gripper to `point` (of the workspace box):
    /// by default, any point; tasks add reach limits. Points inside obstacles are rejected
    /// separately.
    fn accepts_target(&self, point: [f64; 3]) -> bool {
        let _ = point;
        true
    }

    /// The joint the held part of the object turns about, from its keypoints (K × 3 values);
    /// `None` if the object has none (the default). The random policy's turns
    /// ([`RandomPolicyConfig::turn_fraction`]) swing the gripper about it.
    ///
    /// [`RandomPolicyConfig::turn_fraction`]: crate::RandomPolicyConfig::turn_fraction
    fn joint(&self, keypoints: &[f64]) -> Option<Joint> {
        let _ = keypoints;
        None
    }

    /// A fresh simulation for an episode with this seed: the model's initial state with the
    /// obstacles the seed places.
    fn start(&self, seed: u64) -> Result<Simulator>;

    /// The start state and the scene's solids (for the SDF) of a fresh episode with this seed.
    fn reset(&self, seed: u64) -> Result<(PhysicsState, Scene)> {
        let sim = self.start(seed)?;
        Ok((sim.state(), sim.scene()?))
    }

    /// The physics state whose keypoints best match `keypoints` (K × 3 values) with the
    /// gripper at `gripper`, at rest: what a state estimator's output becomes for planners
    /// that roll out from a full state. Fitted from `initial` (the previous fit, when
    /// tracking), else from the seed-0 start; returns the state and the fit's residual.
    fn fit_state(
        &self,
        keypoints: &[f64],
        gripper: [f64; 3],
        initial: Option<&PhysicsState>,
    ) -> Result<(PhysicsState, Fit)> {
        let mut sim = self.start(0)?;
        if let Some(initial) = initial {
            sim.restore(initial)?;
        }
        let fit = sim.fit_keypoints(keypoints, gripper)?;
        Ok((sim.state(), fit))
    }

    /// Task-specific success checks at the end of an episode (`sim` at its final state,
    /// `gripper_path` every gripper position of the episode); `None` if the task has none.
    fn outcome(
        &self,
        sim: &Simulator,
        gripper_path: &[[f64; 3]],
        scene: &Scene,
    ) -> Option<Outcome> {
        let _ = (sim, gripper_path, scene);
        None
    }

    /// Generates the task's test pairs by simulation (what `assets/testsets/<name>.toml`
    /// holds).
    fn generate_pairs(&self) -> Result<Vec<TestPair>>;

    /// Generates the task's validation pairs (what `assets/testsets/<name>-validation.toml`
    /// holds): made like the test pairs but by other rules and seeds, for choosing settings
    /// without touching the test set. By default the task has none.
    fn generate_validation_pairs(&self) -> Result<Vec<TestPair>> {
        Err(TaskError::TestSet {
            path: self.test_set_path(),
            problem: format!("the {} task has no validation set", self.name()),
        })
    }

    /// Generates the task's 50 pairs for statistics (what `assets/testsets/<name>-50.toml`
    /// holds): random scripted motions by stated rules, their start-to-goal distances in the
    /// range of the authored pairs'. By default the task has none.
    fn generate_statistics_pairs(&self) -> Result<Vec<TestPair>> {
        Err(TaskError::TestSet {
            path: self.statistics_set_path(),
            problem: format!("the {} task has no statistics set", self.name()),
        })
    }

    /// The statistics set's path, `assets/testsets/<name>-50.toml`.
    fn statistics_set_path(&self) -> PathBuf {
        assets_dir()
            .join("testsets")
            .join(format!("{}-50.toml", self.name()))
    }

    /// Generates the task's pairs whose obstacles stand in the way (what
    /// `assets/testsets/<name>-obstacles.toml` holds, or with `validation`
    /// `<name>-obstacles-validation.toml`: the same rules, other seeds). By default the task
    /// has none.
    fn generate_obstacle_pairs(&self, validation: bool) -> Result<Vec<TestPair>> {
        let _ = validation;
        Err(TaskError::TestSet {
            path: self.obstacle_set_path(false),
            problem: format!("the {} task has no obstacle set", self.name()),
        })
    }

    /// The obstacle set's path, `assets/testsets/<name>-obstacles.toml` (with `validation`,
    /// `<name>-obstacles-validation.toml`).
    fn obstacle_set_path(&self, validation: bool) -> PathBuf {
        let suffix = if validation { "-validation" } else { "" };
        assets_dir()
            .join("testsets")
            .join(format!("{}-obstacles{suffix}.toml", self.name()))
    }

    /// The validation set's path, `assets/testsets/<name>-validation.toml`.
    fn validation_set_path(&self) -> PathBuf {
        assets_dir()
            .join("testsets")
            .join(format!("{}-validation.toml", self.name()))
    }

    /// The episode of a test pair: its obstacles placed (if it fixes them), its start script
    /// played from the initial state, then its goal script from there to record the goal
    /// path.
    fn episode(&self, pair: &TestPair) -> Result<Episode> {
        let mut sim = self.placed(pair)?;
        pair.start.play(&pair.name, &mut sim, MAX_START_STEPS)?;
        let (start, scene) = (sim.state(), sim.scene()?);
        let mut goal_path = vec![sim.observe().stacked_keypoints()];
        let controls = pair
            .goal_script
            .controls(
                sim.observe().gripper,
                self.model().control().max_delta,
                self.episode_limit(),
            )
            .map_err(|problem| TaskError::Script {
                name: pair.name.clone(),
                problem,
            })?;
        for u in controls {
            sim.step(u)?;
            goal_path.push(sim.observe().stacked_keypoints());
        }
        Ok(Episode {
            name: pair.name.clone(),
            seed: pair.seed,
            start,
            goal: pair.goal.clone(),
            scene,
            limit: self.episode_limit(),
            goal_path,
        })
    }

    /// The obstacles of a test pair's episodes alone (the solids the task places, not the
    /// floor or the table), for measures against them ([`crate::ObstacleMeasures`]).
    fn obstacles(&self, pair: &TestPair) -> Result<Scene> {
        Ok(self.placed(pair)?.obstacles()?)
    }

    /// A fresh simulation for a test pair: its seed's start with the pair's obstacles placed
    /// (if it fixes them).
    fn placed(&self, pair: &TestPair) -> Result<Simulator> {
        let mut sim = self.start(pair.seed)?;
        pair.place_obstacles(&mut sim)?;
        Ok(sim)
    }

    /// The default test set's path, `assets/testsets/<name>.toml`.
    fn test_set_path(&self) -> PathBuf {
        assets_dir()
            .join("testsets")
            .join(format!("{}.toml", self.name()))
    }
}
