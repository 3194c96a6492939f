//! The Decision Diffuser on toy pushes: it learns to plan evenly paced states between the ends
//! it is given, and its inverse dynamics learns the action of each transition; checkpoints
//! resume exactly and the export plans and acts as the EMA model does.

mod common;

use candle_core::Device;
use common::pushes;
use subdiff_baselines::{DecisionDiffuser, DecisionTrainConfig, DecisionTrainer, window_batch};
use subdiff_nn::Trainer;

fn small() -> DecisionTrainConfig {
    let mut config = DecisionTrainConfig::default();
    config.model.plan_length = 16;
    config.model.replan = 4;
    config.model.unet.dim = 16;
    config.model.unet.dim_mults = vec![1, 2];
    config.model.unet.groups = 4;
    config.model.inverse.hidden = 32;
    config.batch_size = 32;
    config.optimizer.learning_rate = 1e-3;
    config.ema_decay = 0.99;
    config
}

/// Over 10 starts, the goal 15 cm ahead or behind (the pushes' 15 steps): the plans' mean
/// distance to the evenly paced path (cm), and how many of the inverse dynamics' actions for
/// 1 cm steps along them push the right way by 0.5 to 1.5 cm.
fn score(model: &DecisionDiffuser) -> (f32, usize) {
    let (mut error, mut right) = (0.0, 0);
    for i in 0..10 {
        let x = -0.05 + 0.01 * i as f32;
        for direction in [1.0f32, -1.0] {
            let goal = x + 0.15 * direction;
            let plan = model
                .plan(&[x, 0.0, 0.0], &[goal, 0.0, 0.0], i as u64)
                .unwrap();
            assert_eq!((plan[0][0], plan[15][0]), (x, goal));
            error += plan
                .iter()
                .enumerate()
                .map(|(j, s)| (s[0] - (x + 0.01 * direction * j as f32)).abs())
                .sum::<f32>()
                / 16.0;
            let gripper = [x - 0.05 * direction, 0.0, 0.0];
            let action = model
                .act(&[x, 0.0, 0.0], &[x + 0.01 * direction, 0.0, 0.0], &gripper)
                .unwrap();
            right += usize::from((0.005..0.015).contains(&(action[0] * direction)));
        }
    }
    (100.0 * error / 20.0, right)
}

#[test]
fn plans_pace_the_way_between_the_ends_and_the_inverse_dynamics_learns_the_push() {
    let dataset = pushes();
    let mut trainer =
        DecisionTrainer::new(&small(), &dataset, (0..40).collect(), &Device::Cpu).unwrap();
    let (error, right) = score(&trainer.ema_model().unwrap());
    assert!(
        error > 2.0 && right <= 10,
        "untrained: {error} cm, {right} of 20"
    );
    for _ in 0..800 {
        assert!(trainer.step().unwrap().is_finite());
    }
    let (error, right) = score(&trainer.ema_model().unwrap());
    assert!(
        error < 1.0 && right >= 18,
        "trained: {error} cm, {right} of 20"
    );
}

#[test]
fn windows_start_anywhere_and_rest_at_the_trajectory_end() {
    use rand::SeedableRng;
    let dataset = pushes();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let batch = window_batch(&dataset, &[0], 200, 16, &mut rng, &Device::Cpu).unwrap();
    // Trajectory 0 goes from x = −0.2 at 1 cm a step to its end at step 30, x = 0.1.
    let windows = batch.states.to_vec3::<f32>().unwrap();
    let (mut padded, mut latest) = (0, 0.0f32);
    for w in &windows {
        let x: Vec<f32> = w.iter().map(|s| s[0]).collect();
        latest = latest.max(x[0]);
        for pair in x.windows(2) {
            let step = pair[1] - pair[0];
            assert!((step - 0.01).abs() < 1e-5 || (step == 0.0 && (pair[1] - 0.1).abs() < 1e-5));
        }
        padded += usize::from(x[15] == x[14]);
    }
    assert!(padded > 50, "{padded} of 200 windows reach past the end");
    assert!(
        (latest - 0.09).abs() < 1e-5,
        "the latest start is step 29, x = {latest}"
    );
}

#[test]
fn checkpoints_resume_bit_for_bit_and_the_export_plans_as_the_ema_model() {
    let dataset = pushes();
    let ids: Vec<usize> = (0..40).collect();
    let device = Device::Cpu;
    let dir = tempfile::tempdir().unwrap();
    let (run, export) = (dir.path().join("run"), dir.path().join("export"));
    let mut trainer = DecisionTrainer::new(&small(), &dataset, ids.clone(), &device).unwrap();
    for _ in 0..5 {
        trainer.step().unwrap();
    }
    trainer.save(&run).unwrap();
    let mut resumed = DecisionTrainer::resume(&run, (&dataset, ids), &device).unwrap();
    assert_eq!(resumed.steps(), 5);
    for _ in 0..3 {
        assert_eq!(trainer.step().unwrap(), resumed.step().unwrap());
    }

    trainer.save(&run).unwrap();
    subdiff_baselines::export::<DecisionDiffuser>(&run, &export).unwrap();
    let loaded = DecisionDiffuser::load(&export, &device).unwrap();
    let ema = trainer.ema_model().unwrap();
    let (start, goal) = ([0.0f32, 0.0, 0.0], [0.1f32, 0.0, 0.0]);
    assert_eq!(
        loaded.plan(&start, &goal, 3).unwrap(),
        ema.plan(&start, &goal, 3).unwrap()
    );
    let gripper = [-0.05, 0.0, 0.0];
    assert_eq!(
        loaded.act(&start, &goal, &gripper).unwrap(),
        ema.act(&start, &goal, &gripper).unwrap()
    );
    let size = |d: &std::path::Path| {
        std::fs::metadata(d.join("tensors.safetensors"))
            .unwrap()
            .len()
    };
    assert!(size(&export) < size(&run) / 2);
    assert!(DecisionTrainer::resume(&export, (&dataset, (0..40).collect()), &device).is_err());

    // States of the wrong size are one clear error.
    let err = loaded.plan(&[0.0; 6], &goal, 0).unwrap_err().to_string();
    assert!(err.contains("states of 3 values"), "{err}");
}
