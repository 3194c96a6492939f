//! Task::fit_state: a state's keypoints → a fitted state → the same keypoints, within 1 mm, for
//! the start and the goal of every authored pair of both tasks.

use subdiff_dynamics::Simulator;
use subdiff_tasks::{MAX_START_STEPS, NotebookTask, RopeTask, Task, TestSet};

fn max_distance(a: &[f64], b: &[f64]) -> f64 {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

fn round_trip(task: &dyn Task) {
    let set = TestSet::read(task.test_set_path(), task).unwrap();
    let mut worst: f64 = 0.0;
    for pair in &set.pairs {
        let mut sim = task.placed(pair).unwrap();
        pair.start
            .play(&pair.name, &mut sim, MAX_START_STEPS)
            .unwrap();
        let start = sim.observe();
        pair.goal_script
            .play(&pair.name, &mut sim, task.episode_limit())
            .unwrap();
        for observed in [start, sim.observe()] {
            let keypoints = observed.stacked_keypoints();
            let (state, fit) = task.fit_state(&keypoints, observed.gripper, None).unwrap();
            let mut fitted = Simulator::new(task.model()).unwrap();
            fitted.restore(&state).unwrap();
            let error = max_distance(&fitted.observe().stacked_keypoints(), &keypoints);
            assert!(
                error < 1e-3,
                "{} {}: {error} m ({fit:?})",
                task.name(),
                pair.name
            );
            assert_eq!(fitted.observe().gripper, observed.gripper);
            worst = worst.max(error);
        }
    }
    eprintln!("{}: worst keypoint error {worst:.2e} m", task.name());
}

#[test]
fn every_rope_pairs_start_and_goal_fit_within_a_millimetre() {
    round_trip(&RopeTask::new().unwrap());
}

#[test]
fn every_notebook_pairs_start_and_goal_fit_within_a_millimetre() {
    round_trip(&NotebookTask::new().unwrap());
}
