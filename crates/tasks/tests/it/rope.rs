//! The rope task and its stored test set.

use subdiff_dynamics::Simulator;
use subdiff_tasks::metric::distance_cm;
use subdiff_tasks::{NotebookTask, RopeTask, Task, TaskError, TestSet, task_by_name};

fn test_set(task: &RopeTask) -> TestSet {
    TestSet::read(task.test_set_path(), task).unwrap()
}

#[test]
fn every_stored_goal_is_reached_by_replaying_its_script_within_the_limit() {
    let task = RopeTask::new().unwrap();
    let set = test_set(&task);
    assert_eq!(set.pairs.len(), 10);
    for pair in &set.pairs {
        let episode = task.episode(pair).unwrap();
        let mut sim = Simulator::new(task.model()).unwrap();
        sim.restore(&episode.start).unwrap();
        let start_distance = distance_cm(&sim.observe().stacked_keypoints(), &pair.goal);
        let steps = pair
            .goal_script
            .play(&pair.name, &mut sim, task.episode_limit())
            .unwrap();
        assert!(steps <= 200, "{}: {steps} steps", pair.name);
        let replayed = distance_cm(&sim.observe().stacked_keypoints(), &pair.goal);
        assert!(
            replayed < 1.0,
            "{}: the replay ends {replayed} cm from the goal",
            pair.name
        );
        // Long-horizon: every goal is far from its start.
        assert!(
            start_distance > 40.0,
            "{}: start only {start_distance} cm away",
            pair.name
        );
    }
}

#[test]
fn the_stored_test_set_is_what_the_generator_produces() {
    let task = RopeTask::new().unwrap();
    let generated = task.generate_pairs().unwrap();
    let stored = test_set(&task);
    for (g, s) in generated.iter().zip(&stored.pairs) {
        assert_eq!(
            (&g.name, g.seed, &g.start, &g.goal_script),
            (&s.name, s.seed, &s.start, &s.goal_script)
        );
        assert!(distance_cm(&g.goal, &s.goal) < 1.0, "{}", g.name);
    }
    let names: Vec<_> = stored.pairs.iter().map(|p| p.name.as_str()).collect();
    assert!(
        names.contains(&"circle") && names.contains(&"s-shape"),
        "{names:?}"
    );
}

#[test]
fn the_stored_validation_set_is_what_its_rules_produce_and_apart_from_the_test_set() {
    let task = RopeTask::new().unwrap();
    let stored = TestSet::read(task.validation_set_path(), &task).unwrap();
    let generated = task.generate_validation_pairs().unwrap();
    assert_eq!(stored.pairs.len(), 10);
    let test = test_set(&task);
    for (g, s) in generated.iter().zip(&stored.pairs) {
        assert_eq!(
            (&g.name, g.seed, &g.goal_script),
            (&s.name, s.seed, &s.goal_script)
        );
        assert!(distance_cm(&g.goal, &s.goal) < 1.0, "{}", g.name);
        assert!(test.pairs.iter().all(|t| t.seed != s.seed));
        // Reachable within the limit, and far from the start.
        let episode = task.episode(s).unwrap();
        assert!(episode.goal_path.len() <= task.episode_limit() + 1);
        assert!(
            distance_cm(&episode.goal_path[0], &s.goal) >= 30.0,
            "{}",
            s.name
        );
    }
}

#[test]
fn the_rope_lies_on_the_table_and_the_scene_is_the_table() {
    let task = RopeTask::new().unwrap();
    let (start, scene) = task.reset(0).unwrap();
    let mut sim = Simulator::new(task.model()).unwrap();
    sim.restore(&start).unwrap();
    for _ in 0..25 {
        sim.step([0.0; 3]).unwrap();
    }
    let rest = sim.observe();
    assert!(
        rest.keypoints.iter().all(|k| (k[2] - 0.01).abs() < 2e-3),
        "{:?}",
        rest.keypoints
    );
    assert_eq!(scene.shapes().len(), 1);
    assert_eq!(scene.shapes()[0].kind(), "plane");
    assert_eq!(task.episode_limit(), 200);
    assert!(task.model().control_period() - 0.02 < 1e-12);
}

#[test]
fn test_sets_of_another_task_or_shape_are_refused() {
    let task = RopeTask::new().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("set.toml");
    let mut set = test_set(&task);
    set.write(&path).unwrap();
    assert!(matches!(
        TestSet::read(&path, &NotebookTask::new().unwrap()),
        Err(TaskError::TestSet { .. })
    ));
    set.pairs[0].goal.pop();
    set.write(&path).unwrap();
    let err = TestSet::read(&path, &task).unwrap_err().to_string();
    assert!(err.contains("the goal needs 30 finite values"), "{err}");
    assert!(matches!(
        task_by_name("pancake"),
        Err(TaskError::UnknownTask(_))
    ));
}

#[test]
fn scripts_that_are_not_finite_out_of_reach_or_endless_are_refused_when_read() {
    let task = RopeTask::new().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("set.toml");
    let read_error = |edit: &dyn Fn(&mut TestSet)| -> String {
        let mut set = test_set(&task);
        edit(&mut set);
        set.write(&path).unwrap();
        match TestSet::read(&path, &task) {
            Err(err @ TaskError::TestSet { .. }) => err.to_string(),
            other => panic!("expected a test-set error, got {other:?}"),
        }
    };
    // Each of these looped or allocated until the machine ran out of memory when played.
    let err = read_error(&|set| set.pairs[0].goal_script.waypoints[0][0] = f64::NAN);
    assert!(
        err.contains("goal_script") && err.contains("not finite"),
        "{err}"
    );
    let err = read_error(&|set| set.pairs[1].start.waypoints.push([0.0, 1e12, 0.01]));
    assert!(
        err.contains("start") && err.contains("outside the task's reach"),
        "{err}"
    );
    let err = read_error(&|set| set.pairs[2].goal_script.settle = 100_000_000_000);
    assert!(err.contains("limit of 200 control steps"), "{err}");
    let err = read_error(&|set| set.pairs[2].start.settle = 100_000_000_000);
    assert!(err.contains("limit of 2000 control steps"), "{err}");
    assert!(
        err.contains(&format!("pair `{}`", test_set(&task).pairs[2].name)),
        "{err}"
    );
    // Scripts of valid pairs may reach beyond the random policy's workspace, within the margin.
    let beyond = task.workspace().max[0] + 0.3;
    let mut set = test_set(&task);
    set.pairs[0].start.waypoints.push([beyond, 0.0, 0.01]);
    set.write(&path).unwrap();
    assert!(TestSet::read(&path, &task).is_ok());
}
