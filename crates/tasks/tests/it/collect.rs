//! Collecting with the random policy: determinism, shards, resumption, coverage.

use subdiff_dataset::Dataset;
use subdiff_tasks::{
    CollectPlan, RandomPolicyConfig, RopeTask, Task, collect, collect_trajectory, coverage,
    parts_dir,
};

fn config() -> RandomPolicyConfig {
    RandomPolicyConfig {
        steps: 12,
        ..RandomPolicyConfig::default()
    }
}

fn plan(shard: (usize, usize)) -> CollectPlan {
    CollectPlan {
        episodes: 6,
        seed: 5,
        shard,
        chunk_size: 2,
    }
}

fn run(threads: usize, shard: (usize, usize), out: &std::path::Path) -> Dataset {
    let task = RopeTask::new().unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| collect(&task, &config(), &plan(shard), out, &|_| {}))
        .unwrap()
}

#[test]
fn a_run_gives_the_same_file_bytes_at_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (one, two) = (
        dir.path().join("one.safetensors"),
        dir.path().join("two.safetensors"),
    );
    let dataset = run(1, (0, 1), &one);
    run(2, (0, 1), &two);
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
    assert!(!parts_dir(&one).exists(), "the parts folder is removed");
    assert_eq!(Dataset::read(&one).unwrap(), dataset);
    assert_eq!((dataset.len(), dataset.steps()), (6, 12));
    // The policy moves the gripper, within the step bound, and records what it applied.
    let actions = dataset.actions(0);
    assert!(
        actions
            .chunks_exact(3)
            .all(|u| u.iter().map(|x| x * x).sum::<f32>().sqrt() <= 0.02 + 1e-6)
    );
    assert!(actions.iter().any(|&x| x.abs() > 1e-3));
    let g = dataset.gripper(0);
    let moved: f32 = (0..3)
        .map(|c| (g[12 * 3 + c] - g[c]).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!(moved > 0.02, "the gripper moved {moved} m");
}

#[test]
fn shards_merge_into_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let whole = run(2, (0, 1), &dir.path().join("whole.safetensors"));
    let shards: Vec<Dataset> = (0..3)
        .map(|i| run(2, (i, 3), &dir.path().join(format!("{i}.safetensors"))))
        .collect();
    assert!(shards.iter().all(|s| s.len() == 2));
    assert_eq!(Dataset::merge(shards).unwrap(), whole);
}

#[test]
fn an_interrupted_run_keeps_its_finished_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rope.safetensors");
    let task = RopeTask::new().unwrap();
    // As if a previous run had finished chunk 0 (ids 0 and 1) before stopping. Its values are
    // marked, so that reuse (rather than recomputation) shows in the result.
    let mut marked = collect_trajectory(&task, &config(), 5, 0).unwrap();
    marked.actions[0] = 0.0123;
    let second = collect_trajectory(&task, &config(), 5, 1).unwrap();
    let reference = run(2, (0, 1), &dir.path().join("reference.safetensors"));
    let meta = reference.meta().clone();
    let mut chunk = Dataset::new(meta, 12, task.max_obstacles()).unwrap();
    chunk.push(&marked).unwrap();
    chunk.push(&second).unwrap();
    std::fs::create_dir_all(parts_dir(&out)).unwrap();
    chunk
        .write(parts_dir(&out).join("chunk-00000.safetensors"))
        .unwrap();
    // A corrupt chunk 1 is recomputed.
    std::fs::write(
        parts_dir(&out).join("chunk-00001.safetensors"),
        b"truncated",
    )
    .unwrap();

    let mut reported = Vec::new();
    let progress = std::sync::Mutex::new(&mut reported);
    let resumed = collect(&task, &config(), &plan((0, 1)), &out, &|done| {
        progress.lock().unwrap().push(done)
    })
    .unwrap();
    // Each kept chunk at once, each recomputed trajectory as it finishes (in any order).
    reported.sort_unstable();
    assert_eq!(reported, [2, 3, 4, 5, 6]);
    assert_eq!(resumed.actions(0)[0], 0.0123f32);
    assert_eq!(resumed.actions(2), reference.actions(2));
    assert_eq!(resumed.keypoints(3), reference.keypoints(3));
}

#[test]
fn coverage_is_zero_for_a_state_in_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = run(2, (0, 1), &dir.path().join("rope.safetensors"));
    let inside: Vec<f64> = dataset.state(3, 7).iter().map(|&x| f64::from(x)).collect();
    let far: Vec<f64> = inside.iter().map(|x| x + 1.0).collect();
    let c = coverage(&dataset, &[inside, far]);
    assert!(c[0] < 1e-9 && c[1] > 100.0, "{c:?}");
}

#[test]
fn a_trajectorys_scene_is_the_simulators_planes_included() {
    use subdiff_dynamics::Simulator;
    use subdiff_sdf::SignedDistance;
    let dir = tempfile::tempdir().unwrap();
    let rope = RopeTask::new().unwrap();
    // The rope's scene is its table top alone, in every episode: the dataset keeps it.
    let simulator = Simulator::new(rope.model()).unwrap().scene().unwrap();
    let path = dir.path().join("rope.safetensors");
    let dataset = collect(&rope, &config(), &plan((0, 1)), &path, &|_| {}).unwrap();
    let read = Dataset::read(&path).unwrap();
    for i in 0..dataset.len() {
        let scene = read.scene(i);
        assert_eq!(scene.shapes().len(), rope.max_obstacles());
        for point in [[0.1, 0.2, 0.05], [-0.3, 0.0, 0.4], [0.0, 0.0, -0.1]] {
            let (ours, theirs) = (scene.distance(point), simulator.distance(point));
            assert!(
                (ours - theirs).abs() < 1e-6,
                "{point:?}: {ours} vs {theirs}"
            );
        }
    }
    // The notebook's: the floor, the table and the three obstacles, each a row.
    let notebook = subdiff_tasks::NotebookTask::new().unwrap();
    let trajectory = collect_trajectory(&notebook, &config(), 5, 0).unwrap();
    assert_eq!(trajectory.obstacles.len(), notebook.max_obstacles());
    let kinds: Vec<&str> = trajectory.obstacles.iter().map(|s| s.kind()).collect();
    assert_eq!(
        kinds.iter().filter(|&&k| k == "plane").count(),
        1,
        "{kinds:?}"
    );
}

#[test]
fn turns_are_recorded_in_the_dataset_and_checked() {
    let notebook = subdiff_tasks::NotebookTask::new().unwrap();
    let uniform = RandomPolicyConfig {
        steps: 12,
        ..RandomPolicyConfig::default()
    };
    let turning = RandomPolicyConfig {
        turn_fraction: 1.0,
        ..uniform.clone()
    };
    // The paper's policy records nothing, and its trajectories do not change with the
    // setting's existence; turns change them and are recorded.
    assert_eq!(uniform.recorded(), None);
    let plain = collect_trajectory(&notebook, &uniform, 5, 0).unwrap();
    let turned = collect_trajectory(&notebook, &turning, 5, 0).unwrap();
    assert_ne!(plain.keypoints, turned.keypoints);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notebook.safetensors");
    let plan = CollectPlan {
        episodes: 2,
        ..plan((0, 1))
    };
    collect(&notebook, &turning, &plan, &path, &|_| {}).unwrap();
    let policy = Dataset::read(&path).unwrap().meta().policy.clone();
    assert_eq!(policy, turning.recorded());
    assert!(policy.unwrap().contains("turn_fraction = 1"));
    let wrong = RandomPolicyConfig {
        turn_fraction: 1.5,
        ..uniform
    };
    let err = collect(&notebook, &wrong, &plan, &path, &|_| {}).unwrap_err();
    assert!(err.to_string().contains("turn_fraction"), "{err}");
}
