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
    let scene = |seed| task.start(seed).unwrap().scene().unwrap();
    let (first, second) = (scene(1), scene(2));
    let kinds: Vec<_> = first.shapes().iter().map(|s| s.kind()).collect();
    assert_eq!(kinds, ["plane", "box", "box", "box", "box"]); // floor, table, three obstacles
    assert_ne!(first, second);
    assert_eq!(first, scene(1));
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

/// The obstacles' centres (x, y) of a scene: its boxes below the table's top but the table.
fn obstacle_centres(scene: &subdiff_sdf::Scene) -> Vec<[f64; 2]> {
    scene
        .shapes()
        .iter()
        .filter_map(|s| match s {
            subdiff_sdf::Shape::Box { pose, half_extents } if half_extents[0] < 0.1 => {
                Some([pose.position[0], pose.position[1]])
            }
            _ => None,
        })
        .collect()
}

#[test]
fn collection_places_obstacles_anywhere_in_front_of_the_table_the_way_included() {
    let task = NotebookTask::new().unwrap();
    let mut in_the_way = 0;
    for seed in 0..40 {
        let (_, scene) = task.reset(seed).unwrap();
        let centres = obstacle_centres(&scene);
        assert_eq!(centres.len(), 3, "seed {seed}");
        for c in &centres {
            assert!(
                (-0.45..=0.29).contains(&c[0]) && c[1].abs() <= 0.45,
                "{c:?}"
            );
        }
        // Between the notebook's floor start and the table.
        in_the_way += centres
            .iter()
            .filter(|c| (0.1..=0.29).contains(&c[0]) && c[1].abs() < 0.2)
            .count();
        // The table's top stays free.
        assert!(scene.distance([0.55, 0.0, 0.32]) > 0.0);
    }
    assert!(
        in_the_way >= 3,
        "{in_the_way} obstacles in the way in 40 scenes"
    );
}

#[test]
fn the_obstacle_sets_are_their_rules_output_a_wall_in_the_way_cleared_by_the_script() {
    let task = NotebookTask::new().unwrap();
    let plain = TestSet::read(task.test_set_path(), &task).unwrap();
    for (validation, count) in [(false, 10), (true, 5)] {
        let stored = TestSet::read(task.obstacle_set_path(validation), &task).unwrap();
        let generated = task.generate_obstacle_pairs(validation).unwrap();
        assert_eq!((stored.pairs.len(), generated.len()), (count, count));
        for (g, s) in generated.iter().zip(&stored.pairs) {
            assert_eq!(
                (&g.name, g.seed, &g.start, &g.goal_script, &g.obstacles),
                (&s.name, s.seed, &s.start, &s.goal_script, &s.obstacles)
            );
            assert!(distance_cm(&g.goal, &s.goal) < 1.0, "{}", g.name);
            assert!(plain.pairs.iter().all(|p| p.seed != s.seed));
            let episode = task.episode(s).unwrap();
            let centres = obstacle_centres(&episode.scene);
            let wall = centres
                .iter()
                .filter(|c| (0.2..=0.29).contains(&c[0]) && c[1].abs() <= 0.17)
                .count();
            assert_eq!(wall, 2, "{}: {centres:?}", s.name);
            // The script's own path passes every check, clearance included.
            let mut sim = Simulator::new(task.model()).unwrap();
            sim.restore(&episode.start).unwrap();
            let mut path = vec![sim.observe().gripper];
            let controls = s
                .goal_script
                .controls(path[0], task.model().control().max_delta, 350)
                .unwrap();
            for u in controls {
                sim.step(u).unwrap();
                path.push(sim.observe().gripper);
            }
            let outcome = task.outcome(&sim, &path, &episode.scene).unwrap();
            assert!(outcome.success(), "{}: {outcome:?}", s.name);
            // The obstacles alone are the three boxes, and the script clears them by 3 cm.
            let obstacles = task.obstacles(s).unwrap();
            assert_eq!(obstacles.shapes().len(), 3);
            let clearance = path
                .iter()
                .map(|&p| obstacles.distance(p))
                .fold(f64::INFINITY, f64::min);
            assert!(clearance >= 0.03, "{}: {clearance}", s.name);
        }
    }
    // The two sets are apart.
    let test = task.generate_obstacle_pairs(false).unwrap();
    let validation = task.generate_obstacle_pairs(true).unwrap();
    assert!(
        test.iter()
            .all(|t| validation.iter().all(|v| v.seed != t.seed))
    );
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
