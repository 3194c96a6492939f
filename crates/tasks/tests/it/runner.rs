//! The episode runner, driven by a scripted planner (a stand-in for a method, inside this test).

use std::time::Duration;

use subdiff_dynamics::{Observation, PhysicsState};
use subdiff_tasks::{
    Episode, PlanStep, Planner, PlannerError, RopeTask, Task, TestSet, run_episode,
    run_episode_with_progress,
};

/// Replays a fixed list of controls, then holds still.
struct Replay {
    controls: Vec<[f64; 3]>,
    resets: usize,
    /// The goal's length at the last reset.
    goal_len: usize,
}

impl Planner for Replay {
    fn name(&self) -> &str {
        "replay"
    }

    fn reset(&mut self, episode: &Episode) -> Result<(), PlannerError> {
        self.goal_len = episode.goal.len();
        self.resets += 1;
        Ok(())
    }

    fn plan(
        &mut self,
        _: &Observation,
        _: &PhysicsState,
        step: usize,
    ) -> Result<PlanStep, PlannerError> {
        let command = self.controls.get(step).copied().unwrap_or([0.0; 3]);
        Ok(PlanStep {
            command,
            subgoals: 0,
            generation: None,
            elapsed: Duration::from_millis(1),
        })
    }
}

#[test]
fn the_runner_records_the_metric_at_every_step() {
    let task = RopeTask::new().unwrap();
    let set = TestSet::read(task.test_set_path(), &task).unwrap();
    let pair = &set.pairs[2];
    let episode = task.episode(pair).unwrap();
    let mut sim = subdiff_dynamics::Simulator::new(task.model()).unwrap();
    sim.restore(&episode.start).unwrap();
    let controls = pair
        .goal_script
        .controls(sim.observe().gripper, 0.02, task.episode_limit())
        .unwrap();
    let controls_len = controls.len();
    let mut planner = Replay {
        controls,
        resets: 0,
        goal_len: 0,
    };
    let mut told = Vec::new();
    let record =
        run_episode_with_progress(&task, &mut planner, &episode, Some(120), &mut |s, d| {
            told.push((s, d))
        })
        .unwrap();
    // Told after every step, with the distance the record keeps.
    let expected: Vec<(usize, f64)> = (1..=120).map(|s| (s, record.distances_cm[s])).collect();
    assert_eq!(told, expected);
    assert_eq!(planner.resets, 1);
    assert_eq!(planner.goal_len, 30);
    assert_eq!(record.distances_cm.len(), 121);
    assert_eq!(record.gripper.len(), 121);
    assert!(record.distances_cm[0] > 40.0);
    assert!(
        record.min_distance_cm() < 1.0,
        "{}",
        record.min_distance_cm()
    );
    assert_eq!(record.planning_time, Duration::from_millis(120));
    assert_eq!(record.steps.len(), 120);
    assert_eq!(record.start_keypoints.len(), 30);
    // The trajectory holds every state the metric was taken of.
    assert_eq!(record.trajectory.len(), 121);
    assert_eq!(record.trajectory[0], record.start_keypoints);
    assert_eq!(record.trajectory.last(), Some(&record.final_keypoints));
    for (keypoints, distance) in record.trajectory.iter().zip(&record.distances_cm) {
        assert_eq!(
            subdiff_tasks::metric::distance_cm(keypoints, &episode.goal),
            *distance
        );
    }
    // The episode's goal path is the goal script's: it ends at the goal.
    let last = episode.goal_path.last().unwrap();
    assert!(subdiff_tasks::metric::distance_cm(last, &episode.goal) < 0.01);
    assert_eq!(episode.goal_path.len(), controls_len + 1);
}

#[test]
fn a_failing_planner_is_an_error_naming_it_and_the_step() {
    struct Broken;
    impl Planner for Broken {
        fn name(&self) -> &str {
            "broken"
        }
        fn reset(&mut self, _: &Episode) -> Result<(), PlannerError> {
            Ok(())
        }
        fn plan(
            &mut self,
            _: &Observation,
            _: &PhysicsState,
            step: usize,
        ) -> Result<PlanStep, PlannerError> {
            if step == 3 {
                Err("out of ideas".into())
            } else {
                Ok(PlanStep {
                    command: [0.0; 3],
                    subgoals: 0,
                    generation: None,
                    elapsed: Duration::ZERO,
                })
            }
        }
    }
    let task = RopeTask::new().unwrap();
    let (start, scene) = task.reset(0).unwrap();
    let episode = subdiff_tasks::Episode {
        name: "straight".into(),
        seed: 0,
        start,
        goal: vec![0.0; 30],
        scene,
        limit: 200,
        goal_path: Vec::new(),
    };
    let err = run_episode(&task, &mut Broken, &episode, Some(10)).unwrap_err();
    assert_eq!(err.to_string(), "planner broken at step 3: out of ideas");
}

#[test]
fn obstacle_measures_count_against_the_obstacles_alone() {
    use subdiff_sdf::{Pose, Scene, Shape};
    use subdiff_tasks::{EpisodeRecord, Generation, ObstacleMeasures, StepRecord};
    // A 0.2 m cube centred at (1, 0, 0.1).
    let cube = Scene::new(vec![Shape::Box {
        pose: Pose::at([1.0, 0.0, 0.1]),
        half_extents: [0.1; 3],
    }])
    .unwrap();
    let generation = |chain: Vec<Vec<f64>>| StepRecord {
        subgoals: chain.len(),
        generation: Some(Generation {
            chain,
            level: 1,
            max_distance: 0.0,
            seconds: 0.0,
        }),
        seconds: 0.0,
    };
    let record = EpisodeRecord {
        name: "through".into(),
        distances_cm: vec![1.0; 3],
        // The gripper passes 3 cm into the cube's top face.
        gripper: vec![[0.0, 0.0, 0.5], [1.0, 0.0, 0.17], [2.0, 0.0, 0.5]],
        start_keypoints: Vec::new(),
        trajectory: Vec::new(),
        final_keypoints: Vec::new(),
        goal: Vec::new(),
        planning_time: Duration::ZERO,
        steps: vec![
            // Two keypoints of four inside (one in the centre, one just inside a face).
            generation(vec![vec![1.0, 0.0, 0.1, 0.0, 0.0, 0.0]]),
            StepRecord {
                subgoals: 1,
                generation: None,
                seconds: 0.0,
            },
            generation(vec![vec![1.09, 0.0, 0.1, 1.0, 0.0, 0.25]]),
        ],
        outcome: None,
        diverged: None,
    };
    let measures = record.obstacle_measures(&cube).unwrap();
    assert!((measures.gripper_clearance + 0.03).abs() < 1e-12);
    assert_eq!(
        (
            measures.subgoal_keypoints_inside,
            measures.subgoal_keypoints
        ),
        (2, 4)
    );
    assert_eq!(
        record.obstacle_measures(&Scene::default()),
        None::<ObstacleMeasures>
    );
    // The rope's scene has no obstacles: the table alone.
    let task = RopeTask::new().unwrap();
    let set = TestSet::read(task.test_set_path(), &task).unwrap();
    assert!(task.obstacles(&set.pairs[0]).unwrap().shapes().is_empty());
}

/// A slide joint on a stiff spring, welded to the gripper, integrated with a far too long
/// explicit step: at rest it stays put; the first move of the gripper makes qacc explode.
const UNSTABLE: &str = r#"<mujoco><option timestep="0.05" integrator="Euler"/><worldbody>
    <body name="b"><joint type="slide" axis="1 0 0" stiffness="1e9"/>
      <geom type="sphere" size="0.1" mass="0.001"/><site name="k0"/></body>
    <body name="gripper" mocap="true"/></worldbody>
    <equality><weld body1="gripper" body2="b"/></equality></mujoco>"#;

/// A task over the unstable model, with one success check that always passes.
struct Unstable(subdiff_dynamics::Model);

impl Task for Unstable {
    fn name(&self) -> &'static str {
        "unstable"
    }
    fn model(&self) -> &subdiff_dynamics::Model {
        &self.0
    }
    fn episode_limit(&self) -> usize {
        20
    }
    fn max_obstacles(&self) -> usize {
        0
    }
    fn rigid_pairs(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn surface(&self) -> subdiff_tasks::Surface {
        subdiff_tasks::Surface {
            segments: Vec::new(),
            quads: Vec::new(),
        }
    }
    fn workspace(&self) -> subdiff_tasks::Aabb {
        subdiff_tasks::Aabb {
            min: [-1.0; 3],
            max: [1.0; 3],
        }
    }
    fn start(&self, _: u64) -> subdiff_tasks::Result<subdiff_dynamics::Simulator> {
        Ok(subdiff_dynamics::Simulator::new(&self.0)?)
    }
    fn outcome(
        &self,
        sim: &subdiff_dynamics::Simulator,
        _: &[[f64; 3]],
        _: &subdiff_sdf::Scene,
    ) -> Option<subdiff_tasks::Outcome> {
        let x = sim.observe().stacked_keypoints()[0];
        Some(subdiff_tasks::Outcome {
            checks: vec![subdiff_tasks::Check {
                name: "keypoint finite".into(),
                value: x,
                passed: x.is_finite(),
            }],
        })
    }
    fn generate_pairs(&self) -> subdiff_tasks::Result<Vec<subdiff_tasks::TestPair>> {
        Ok(Vec::new())
    }
}

#[test]
fn a_command_the_physics_cannot_follow_ends_the_episode_as_a_failure() {
    let model = subdiff_dynamics::Model::from_xml_str(UNSTABLE, Default::default()).unwrap();
    let task = Unstable(model);
    let (start, scene) = task.reset(0).unwrap();
    let episode = Episode {
        name: "explode".into(),
        seed: 0,
        start,
        goal: vec![0.5, 0.0, 0.0],
        scene,
        limit: 20,
        goal_path: Vec::new(),
    };
    let mut planner = Replay {
        controls: vec![[0.0; 3], [0.0; 3], [0.0; 3], [0.01, 0.0, 0.0]],
        resets: 0,
        goal_len: 0,
    };
    let record = run_episode(&task, &mut planner, &episode, None).unwrap();
    // Three stable steps, then the move that diverges: planned, not simulated.
    assert_eq!(record.steps.len(), 4);
    assert_eq!(record.distances_cm.len(), 4);
    assert!(record.distances_cm.iter().all(|d| d.is_finite()));
    assert!(record.final_keypoints.iter().all(|x| x.is_finite()));
    let diverged = record.diverged.as_deref().expect("the episode diverged");
    assert!(diverged.contains("BADQACC"), "{diverged}");
    let outcome = record.outcome.as_ref().unwrap();
    assert!(outcome.checks[0].passed, "the last stable state is checked");
    assert!(!outcome.success());
    assert_eq!(outcome.checks[1].value, 3.0);

    // A NaN command stays the planner's error.
    let mut planner = Replay {
        controls: vec![[f64::NAN, 0.0, 0.0]],
        resets: 0,
        goal_len: 0,
    };
    let err = run_episode(&task, &mut planner, &episode, None).unwrap_err();
    assert!(err.to_string().contains("NaN"), "{err}");
}
