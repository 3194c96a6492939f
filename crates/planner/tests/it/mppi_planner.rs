//! MPPI alone on the rope, briefly: it closes in on the goal, deterministically per seed.

use subdiff_mppi::{GoalSetConfig, MppiConfig};
use subdiff_planner::MppiPlanner;
use subdiff_tasks::{RopeTask, Task, TestSet, run_episode};

fn run(seed: u64) -> Vec<f64> {
    let task = RopeTask::new().unwrap();
    let set = TestSet::read(task.test_set_path(), &task).unwrap();
    let mut episode = task.episode(&set.pairs[4]).unwrap();
    episode.seed = seed;
    let config = MppiConfig {
        num_samples: 24,
        horizon: 6,
        ..MppiConfig::default()
    };
    let mut planner = MppiPlanner::new(task.model(), config, GoalSetConfig::default(), 2).unwrap();
    run_episode(&task, &mut planner, &episode, Some(15))
        .unwrap()
        .distances_cm
}

#[test]
fn mppi_alone_closes_in_on_the_goal_and_repeats_itself() {
    let distances = run(3);
    assert!(distances[15] < distances[0] - 10.0, "{distances:?}");
    assert_eq!(distances, run(3));
    assert_ne!(distances, run(4));
}
