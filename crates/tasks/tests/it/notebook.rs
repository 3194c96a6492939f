//! The notebook task and its stored test set.

use subdiff_dynamics::Simulator;
use subdiff_sdf::SignedDistance;
use subdiff_tasks::metric::distance_cm;
use subdiff_tasks::{NotebookTask, Task, TestSet};

#[test]
fn every_stored_goal_is_a_closed_notebook_on_the_table_reached_by_its_script() {
    let task = NotebookTask::new().unwrap();
    let set = TestSet::read(task.test_set_path(), &task).unwrap();
    assert_eq!(set.pairs.len(), 10);
    for pair in &set.pairs {
        let episode = task.episode(pair).unwrap();
        let mut sim = Simulator::new(task.model()).unwrap();
        sim.restore(&episode.start).unwrap();
        let start = sim.observe();
        // At the start the notebook lies open on the floor: every check fails but clearance.
        let before = task
            .outcome(&sim, &[start.gripper], &episode.scene)
            .unwrap();
        assert!(
            !before.checks[0].passed && !before.checks[1].passed,
            "{}: {before:?}",
            pair.name
        );
        let controls = pair
            .goal_script
            .controls(start.gripper, task.model().control().max_delta, usize::MAX)
            .unwrap();
        assert!(
            controls.len() <= 350,
            "{}: {} steps",
            pair.name,
            controls.len()
        );
        let mut path = vec![start.gripper];
        for u in controls {
            sim.step(u).unwrap();
            path.push(sim.observe().gripper);
        }
        let replayed = distance_cm(&sim.observe().stacked_keypoints(), &pair.goal);
        assert!(
            replayed < 1.0,
            "{}: the replay ends {replayed} cm from the goal",
            pair.name
        );
        let outcome = task.outcome(&sim, &path, &episode.scene).unwrap();
        assert!(outcome.success(), "{}: {outcome:?}", pair.name);
    }
}

#[test]
fn each_seed_places_the_obstacles_clear_of_the_notebook_and_the_table() {
    let task = NotebookTask::new().unwrap();
    let (_, first) = task.reset(1).unwrap();
    let (_, second) = task.reset(2).unwrap();
    let kinds: Vec<_> = first.shapes().iter().map(|s| s.kind()).collect();
    assert_eq!(kinds, ["plane", "box", "box", "box", "box"]); // floor, table, three obstacles
    assert_ne!(first, second);
    assert_eq!(first, task.reset(1).unwrap().1);
    for scene in [&first, &second] {
        // The notebook's footprint and the table's top are free.
        for p in [
            [-0.14, 0.1, 0.05],
            [0.14, -0.1, 0.05],
            [0.0, 0.0, 0.3],
            [0.55, 0.0, 0.32],
        ] {
            assert!(scene.distance(p) > 0.0, "{p:?} in {scene:?}");
        }
    }
    // The floor, the table and the three obstacles: every solid of the scene.
    assert_eq!(task.max_obstacles(), 5);
    assert_eq!(first.shapes().len(), task.max_obstacles());
}

#[test]
fn collection_starts_lie_at_rest_on_the_table_or_the_floor_open_and_closed() {
    let task = NotebookTask::new().unwrap();
    let (mut on_table, mut on_floor, mut open, mut closed) = (0, 0, 0, 0);
    for seed in 0..16 {
        let (state, scene) = task.reset(seed).unwrap();
        let mut sim = Simulator::new(task.model()).unwrap();
        sim.restore(&state).unwrap();
        let before = sim.observe();
        let lowest = before
            .keypoints
            .iter()
            .map(|k| k[2])
            .fold(f64::INFINITY, f64::min);
        if lowest > 0.29 {
            on_table += 1;
        } else if lowest < 0.05 {
            on_floor += 1;
        }
        let hinge = sim.joint_position("spine").unwrap();
        if hinge > -0.3 {
            open += 1;
        } else if hinge < -2.8 {
            closed += 1;
        }
        // Nothing inside a solid, and at rest: ten more still steps hardly move it.
        for k in &before.keypoints {
            assert!(scene.distance(*k) > -0.002, "seed {seed}: {k:?} in a solid");
        }
        for _ in 0..10 {
            sim.step([0.0; 3]).unwrap();
        }
        let moved = distance_cm(
            &sim.observe().stacked_keypoints(),
            &before.stacked_keypoints(),
        );
        assert!(moved < 0.5, "seed {seed}: moved {moved} cm while still");
        assert_eq!(task.reset(seed).unwrap().0, state, "seed {seed} repeats");
    }
    assert!(
        on_table >= 4 && on_floor >= 4 && open >= 3 && closed >= 3,
        "{on_table} on the table, {on_floor} on the floor, {open} open, {closed} closed"
    );
}

#[test]
fn a_pair_may_fix_its_obstacles_and_pairs_without_them_are_unchanged() {
    use subdiff_sdf::SignedDistance;
    use subdiff_tasks::ObstaclePose;
    let task = NotebookTask::new().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("set.toml");
    // The frozen set, read and written again: the same bytes (no `obstacles` appears).
    let frozen = std::fs::read_to_string(task.test_set_path()).unwrap();
    let mut set = TestSet::read(task.test_set_path(), &task).unwrap();
    set.write(&path).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), frozen);

    // An obstacle fixed by the pair stands where it says in the episode's scene.
    let spot = [0.0, 0.3, 0.12];
    set.pairs[0].obstacles = vec![ObstaclePose {
        body: "obstacle0".into(),
        position: spot,
        orientation: [1.0, 0.0, 0.0, 0.0],
    }];
    set.write(&path).unwrap();
    let read = TestSet::read(&path, &task).unwrap();
    assert_eq!(read.pairs[0].obstacles, set.pairs[0].obstacles);
    let episode = task.episode(&read.pairs[0]).unwrap();
    assert!(
        episode.scene.distance(spot) < 0.0,
        "no obstacle at {spot:?}"
    );

    // An unknown body, the gripper, or a pose out of reach is refused when read.
    for (body, position, problem) in [
        ("obstacle9", spot, "no body named `obstacle9`"),
        ("gripper", spot, "the gripper moves by controls"),
        ("obstacle0", [40.0, 0.0, 0.0], "outside the task's reach"),
    ] {
        set.pairs[0].obstacles[0].body = body.into();
        set.pairs[0].obstacles[0].position = position;
        set.write(&path).unwrap();
        let err = TestSet::read(&path, &task).unwrap_err().to_string();
        assert!(err.contains(problem) && err.contains("set.toml"), "{err}");
    }
}
