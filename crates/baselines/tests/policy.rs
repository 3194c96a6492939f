//! The goal-conditioned Diffusion Policy on toy data where only the goal tells the way: it
//! learns to act towards the goal from hindsight relabelling; checkpoints resume exactly and
//! the export acts as the EMA policy does.

mod common;

use candle_core::Device;
use common::pushes;
use subdiff_baselines::{DiffusionPolicy, PolicyTrainConfig, PolicyTrainer};
use subdiff_nn::Trainer;

fn small() -> PolicyTrainConfig {
    let mut config = PolicyTrainConfig::default();
    config.model.chunk_length = 8;
    config.model.execute = 4;
    config.model.unet.dim = 16;
    config.model.unet.dim_mults = vec![1, 2];
    config.model.unet.groups = 4;
    config.batch_size = 32;
    config.optimizer.learning_rate = 1e-3;
    config.ema_decay = 0.99;
    config
}

/// The mean x of a chunk's actions from `x`, with the goal at `goal_x`.
fn push_x(policy: &DiffusionPolicy, x: f32, goal_x: f32, seed: u64) -> f32 {
    let history = vec![vec![x, 0.0, 0.0, x, 0.0, 0.0]; 2];
    let chunk = policy.act(&history, &[goal_x, 0.0, 0.0], seed).unwrap();
    chunk.iter().map(|a| a[0]).sum::<f32>() / chunk.len() as f32
}

#[test]
fn the_policy_acts_towards_the_goal_it_was_never_told_but_in_hindsight() {
    let dataset = pushes();
    let mut trainer =
        PolicyTrainer::new(&small(), &dataset, (0..40).collect(), &Device::Cpu).unwrap();
    // Chunks from 20 positions, the goal 15 cm ahead and 15 cm behind: how many push towards it.
    let towards = |policy: &DiffusionPolicy| {
        (0..20)
            .map(|i| {
                let x = -0.1 + 0.01 * i as f32;
                usize::from(push_x(policy, x, x + 0.15, i) > 0.004)
                    + usize::from(push_x(policy, x, x - 0.15, 100 + i) < -0.004)
            })
            .sum::<usize>()
    };
    let untrained = towards(&trainer.ema_model().unwrap());
    assert!(untrained <= 24, "{untrained} of 40 before training");
    for _ in 0..1500 {
        assert!(trainer.step().unwrap().is_finite());
    }
    let right = towards(&trainer.ema_model().unwrap());
    assert!(right >= 36, "{right} of 40 chunks pushed towards the goal");
}

#[test]
fn checkpoints_resume_bit_for_bit_and_the_export_acts_as_the_ema_model() {
    let dataset = pushes();
    let ids: Vec<usize> = (0..40).collect();
    let device = Device::Cpu;
    let dir = tempfile::tempdir().unwrap();
    let (run, export) = (dir.path().join("run"), dir.path().join("export"));
    let mut trainer = PolicyTrainer::new(&small(), &dataset, ids.clone(), &device).unwrap();
    for _ in 0..5 {
        trainer.step().unwrap();
    }
    trainer.save(&run).unwrap();
    let mut resumed = PolicyTrainer::resume(&run, (&dataset, ids), &device).unwrap();
    assert_eq!(resumed.steps(), 5);
    for _ in 0..3 {
        assert_eq!(trainer.step().unwrap(), resumed.step().unwrap());
    }

    trainer.save(&run).unwrap();
    subdiff_baselines::export::<DiffusionPolicy>(&run, &export).unwrap();
    let loaded = DiffusionPolicy::load(&export, &device).unwrap();
    let ema = trainer.ema_model().unwrap();
    assert_eq!(push_x(&loaded, 0.0, 0.1, 3), push_x(&ema, 0.0, 0.1, 3));
    // The export holds no optimiser moments: it is smaller, and training cannot resume from it.
    let size = |d: &std::path::Path| {
        std::fs::metadata(d.join("tensors.safetensors"))
            .unwrap()
            .len()
    };
    assert!(size(&export) < size(&run) / 2);
    assert!(PolicyTrainer::resume(&export, (&dataset, (0..40).collect()), &device).is_err());

    // A history of the wrong length is one clear error.
    let err = loaded
        .act(&[vec![0.0; 6]], &[0.0; 3], 0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("reads 2 observations"), "{err}");
}
