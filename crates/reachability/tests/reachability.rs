//! The reachability model on a synthetic dataset whose travel times are known: a point moving
//! at constant speed along a line (states K = 1 keypoint), so that states t steps apart are
//! exactly t steps apart.

use candle_core::{D, Device, Tensor};
use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
use subdiff_nn::Trainer;
use subdiff_reachability::{
    ReachabilityConfig, ReachabilityModel, ReachabilityTrainer, evaluate, soft_min,
};

fn line_dataset() -> Dataset {
    line_dataset_of(40)
}

/// `count` trajectories of a point moving 1 cm a step along its own line.
fn line_dataset_of(count: u64) -> Dataset {
    let meta = DatasetMeta {
        task: "line".into(),
        timestep: 0.01,
        substeps: 1,
        seed: 0,
        keypoint_names: vec!["k0".into()],
        model: None,
        policy: None,
    };
    let steps = 60;
    let mut dataset = Dataset::new(meta, steps, 0).unwrap();
    for id in 0..count {
        // Each trajectory starts elsewhere and moves 1 cm a step along its own direction.
        let angle = id as f64 * 0.7;
        let start = [
            0.3 * (id as f64 * 1.3).sin(),
            0.3 * (id as f64 * 0.9).cos(),
            0.0,
        ];
        let keypoints = (0..=steps)
            .flat_map(|t| {
                [
                    start[0] + 0.01 * t as f64 * angle.cos(),
                    start[1] + 0.01 * t as f64 * angle.sin(),
                    0.0,
                ]
            })
            .collect();
        let gripper = vec![0.0; (steps + 1) * 3];
        let actions = vec![0.0; steps * 3];
        dataset
            .push(&Trajectory {
                id,
                keypoints,
                gripper,
                actions,
                obstacles: vec![],
            })
            .unwrap();
    }
    dataset
}

fn config(steps: usize) -> ReachabilityConfig {
    ReachabilityConfig {
        hidden: 64,
        layers: 2,
        batch_size: 128,
        steps,
        holdout_every: 5,
        ..ReachabilityConfig::default()
    }
}

#[test]
fn the_soft_minimum_spans_the_smallest_likely_bin_to_the_mean() {
    // p = ½ on bin 0 (1 step) and ½ on bin 9 (10 steps).
    let mut p = vec![1e-12f32; 10];
    p[0] = 0.5;
    p[9] = 0.5;
    let log_p = Tensor::new(p.as_slice(), &Device::Cpu)
        .unwrap()
        .log()
        .unwrap()
        .unsqueeze(0)
        .unwrap();
    let at = |alpha| soft_min(&log_p, alpha).unwrap().to_vec1::<f32>().unwrap()[0];
    let sharp = at(0.1);
    assert!((sharp - (1.0 + 0.1 * 2f32.ln())).abs() < 1e-3, "{sharp}");
    assert!((at(1e4) - 5.5).abs() < 1e-2, "{}", at(1e4)); // the mean
    assert!(at(0.1) < at(1.0) && at(1.0) < at(8.0));
    let _ = log_p.dim(D::Minus1).unwrap();
}

#[test]
fn negatives_from_other_trajectories_teach_that_unrelated_states_are_far() {
    // The paper's labels: pairs over the whole trajectory, and states of two trajectories in
    // the last bin. Far pairs of both kinds are evaluated, and d̂ calls almost none reachable.
    let dataset = line_dataset();
    let labels = ReachabilityConfig {
        max_gap: 60,
        negative_fraction: 0.3,
        ..config(400)
    };
    let mut trainer = ReachabilityTrainer::new(&labels, &dataset, &Device::Cpu).unwrap();
    for _ in 0..400 {
        trainer.step().unwrap();
    }
    let e = evaluate(trainer.model(), &dataset, 1000, 10.0, 3).unwrap();
    assert_eq!(e.far_pairs, 1000, "{e:?}");
    assert!(e.far_reachable < 0.1 && e.far_mean > 20.0, "{e:?}");
    // Near pairs' travel times are still learnt.
    assert!(e.improvement() > 0.2, "{e:?}");
}

#[test]
fn training_learns_the_travel_time_of_a_known_motion() {
    let dataset = line_dataset();
    let device = Device::Cpu;
    let mut trainer = ReachabilityTrainer::new(&config(400), &dataset, &device).unwrap();
    let before = evaluate(trainer.model(), &dataset, 1000, 10.0, 3).unwrap();
    let first: f32 = (0..20).map(|_| trainer.step().unwrap()).sum::<f32>() / 20.0;
    for _ in 20..380 {
        trainer.step().unwrap();
    }
    let last: f32 = (0..20).map(|_| trainer.step().unwrap()).sum::<f32>() / 20.0;
    assert!(last < 0.7 * first, "loss {first} -> {last}");
    let after = evaluate(trainer.model(), &dataset, 1000, 10.0, 3).unwrap();
    assert!(
        after.mae < 0.5 * before.mae && after.improvement() > 0.3,
        "{before:?} -> {after:?}"
    );
    // The motion is deterministic, so the classifier's mean (α → ∞) tracks the true travel
    // time and decides d̂ < H well.
    let mean = evaluate(
        &trainer.model().with_temperature(1e4),
        &dataset,
        1000,
        10.0,
        3,
    )
    .unwrap();
    assert!(mean.precision > 0.8 && mean.recall > 0.8, "{mean:?}");
    // Batched distances agree with one-by-one queries, and reachable is d̂ < H.
    let (a, b) = (dataset.state(0, 0), dataset.state(0, 5));
    let pair = trainer.model().distance(a, b).unwrap()[0];
    let both = trainer
        .model()
        .distance(
            &[a, dataset.state(1, 0)].concat(),
            &[b, dataset.state(1, 30)].concat(),
        )
        .unwrap();
    assert_eq!(both[0], pair);
    assert!(both[1] > both[0], "{both:?}");
    assert_eq!(
        trainer
            .model()
            .reachable(a, b, f64::from(pair) + 0.5)
            .unwrap(),
        [true]
    );
}

#[test]
fn a_resumed_run_ends_with_the_same_weights_as_an_uninterrupted_one() {
    let dataset = line_dataset();
    let device = Device::Cpu;
    let weights = |t: &ReachabilityTrainer| t.model().params().flat_values().unwrap();
    let mut whole = ReachabilityTrainer::new(&config(30), &dataset, &device).unwrap();
    for _ in 0..30 {
        whole.step().unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let mut first = ReachabilityTrainer::new(&config(30), &dataset, &device).unwrap();
    for _ in 0..12 {
        first.step().unwrap();
    }
    first.save(dir.path()).unwrap();
    // The saved model, loaded for inference, is the trained one.
    let loaded = ReachabilityModel::load(dir.path(), &device).unwrap();
    let (a, b) = (dataset.state(0, 0), dataset.state(0, 5));
    assert_eq!(
        loaded.distance(a, b).unwrap(),
        first.model().distance(a, b).unwrap()
    );
    assert_eq!(loaded.params().flat_values().unwrap(), weights(&first));
    drop(first);
    let mut resumed = ReachabilityTrainer::resume(dir.path(), &dataset, &device).unwrap();
    assert_eq!(resumed.steps(), 12);
    for _ in 12..30 {
        resumed.step().unwrap();
    }
    assert_eq!(weights(&resumed), weights(&whole));
}

#[test]
fn bad_configs_and_checkpoints_are_refused_with_a_reason() {
    let dataset = line_dataset();
    let device = Device::Cpu;
    let bad = ReachabilityConfig {
        temperature: 0.0,
        ..config(10)
    };
    let err = ReachabilityTrainer::new(&bad, &dataset, &device)
        .err()
        .unwrap();
    assert!(
        err.to_string().contains("temperature must be positive"),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let trainer = ReachabilityTrainer::new(&config(10), &dataset, &device).unwrap();
    trainer.save(dir.path()).unwrap();
    let path = dir.path().join("checkpoint.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("kind = \"reachability\"", "kind = \"diffuser\"");
    std::fs::write(&path, text).unwrap();
    let err = ReachabilityTrainer::resume(dir.path(), &dataset, &device)
        .err()
        .unwrap();
    assert!(
        err.to_string()
            .contains("a `diffuser` checkpoint, not `reachability`"),
        "{err}"
    );
}

#[test]
fn a_dataset_smaller_than_the_holdout_period_holds_out_its_last_trajectory() {
    let device = Device::Cpu;
    // holdout_every = 5: 3 trajectories held out nothing before, and evaluation panicked.
    let small = line_dataset_of(3);
    let mut trainer = ReachabilityTrainer::new(&config(4), &small, &device).unwrap();
    for _ in 0..4 {
        assert!(trainer.step().unwrap().is_finite());
    }
    let e = evaluate(trainer.model(), &small, 200, 10.0, 1).unwrap();
    assert!(e.pairs > 0 && e.mae.is_finite(), "{e:?}");

    let single = line_dataset_of(1);
    let err = ReachabilityTrainer::new(&config(4), &single, &device)
        .err()
        .unwrap();
    assert!(err.to_string().contains("at least 2"), "{err}");
    let err = evaluate(trainer.model(), &single, 200, 10.0, 1)
        .err()
        .unwrap();
    assert!(err.to_string().contains("at least 2"), "{err}");
}
