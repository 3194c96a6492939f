//! The toy 2-D task: chains of points from (−1, 0) to (1, 0) around an obstacle at the
//! origin, half of them going round above ("left") and half below ("right"). Trained on
//! them, the previous level decides the way round for at least 90% of the chains.
//!
//! Still open (see the diffusion issue): the support criterion (90% of sampled points near
//! the data) and the split without coarse-to-fine conditioning are not yet met at a
//! test-sized training budget (after 2,000 steps, 78% of points within 0.2 with the EMA
//! weights, 69% with the raw ones).

use candle_core::Device;
use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
use subdiff_diffusion::{
    DiffuserConfig, DiffusionTrainer, Sampler, ScheduleConfig, TrainConfig, UnetConfig,
};
use subdiff_nn::AdamWConfig;

const T: usize = 16;

/// y = side · h · (1 − x²) with h in [0.5, 1]: the arcs round the obstacle.
fn toy_dataset() -> Dataset {
    let meta = DatasetMeta {
        task: "toy".into(),
        timestep: 0.01,
        substeps: 1,
        seed: 0,
        keypoint_names: vec!["k0".into()],
    };
    let mut dataset = Dataset::new(meta, T, 0).unwrap();
    for id in 0..64u64 {
        let side = if id % 2 == 0 { 1.0 } else { -1.0 };
        let h = 0.5 + 0.5 * ((id / 2) as f64 / 31.0);
        let keypoints = (0..=T)
            .flat_map(|t| {
                let x = -1.0 + 2.0 * t as f64 / T as f64;
                [x, side * h * (1.0 - x * x), 0.0]
            })
            .collect();
        dataset
            .push(&Trajectory {
                id,
                keypoints,
                gripper: vec![0.0; (T + 1) * 3],
                actions: vec![0.0; T * 3],
                obstacles: vec![],
            })
            .unwrap();
    }
    dataset
}

fn config(coarse_to_fine: bool) -> TrainConfig {
    TrainConfig {
        model: DiffuserConfig {
            unet: UnetConfig {
                state_dim: 3,
                local_dim: 8,
                global_dim: 6,
                dim: 16,
                dim_mults: vec![1, 2],
                kernel: 3,
                groups: 8,
            },
            schedule: ScheduleConfig {
                steps: 20,
                ..Default::default()
            },
            hierarchy: vec![2, 3, 5],
            encoder_hidden: 32,
            coarse_to_fine,
            condition_noise: 0.05,
            clip_denoised: 4.0,
        },
        optimizer: AdamWConfig {
            learning_rate: 2e-3,
            ..Default::default()
        },
        batch_size: 32,
        steps: 700,
        ema_decay: 0.99,
        seed: 4,
    }
}

#[test]
fn the_previous_level_decides_the_way_round() {
    let dataset = toy_dataset();
    let device = Device::Cpu;
    let mut trainer =
        DiffusionTrainer::new(&config(true), &dataset, (0..64).collect(), &device).unwrap();
    let first: f32 = (0..20).map(|_| trainer.step().unwrap()).sum::<f32>() / 20.0;
    for _ in 20..1980 {
        trainer.step().unwrap();
    }
    let last: f32 = (0..20).map(|_| trainer.step().unwrap()).sum::<f32>() / 20.0;
    assert!(last < 0.6 * first, "loss {first} -> {last}");

    let model = trainer.ema_model().unwrap();
    let (start, goal) = ([-1.0f32, 0.0, 0.0], [1.0f32, 0.0, 0.0]);
    for (side, label) in [(1.0f32, "above"), (-1.0, "below")] {
        let coarse = vec![start.to_vec(), vec![0.0, 0.8 * side, 0.0], goal.to_vec()];
        let chains = model
            .sample_level(
                &start,
                &goal,
                &coarse,
                &[0.0, 0.5, 1.0],
                5,
                50,
                Sampler::Ddim(10),
                11,
            )
            .unwrap();
        let agree = chains
            .iter()
            .filter(|c| c[1..4].iter().map(|s| s[1]).sum::<f32>() * side > 0.0)
            .count();
        assert!(
            agree >= 45,
            "conditioned {label}: {agree} of 50 chains go {label}"
        );
        assert!(
            chains
                .iter()
                .flatten()
                .flatten()
                .all(|v| v.is_finite() && v.abs() < 10.0)
        );
    }
}

#[test]
fn a_resumed_run_matches_an_uninterrupted_one() {
    let dataset = toy_dataset();
    let device = Device::Cpu;
    let short = TrainConfig {
        steps: 10,
        ..config(true)
    };
    let weights = |t: &DiffusionTrainer| t.model().unet().params().flat_values().unwrap();
    let mut whole = DiffusionTrainer::new(&short, &dataset, (0..64).collect(), &device).unwrap();
    for _ in 0..10 {
        whole.step().unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let mut first = DiffusionTrainer::new(&short, &dataset, (0..64).collect(), &device).unwrap();
    for _ in 0..4 {
        first.step().unwrap();
    }
    first.save(dir.path()).unwrap();
    let mut resumed =
        DiffusionTrainer::resume(dir.path(), &dataset, (0..64).collect(), &device).unwrap();
    for _ in 4..10 {
        resumed.step().unwrap();
    }
    assert_eq!(weights(&resumed), weights(&whole));
    let ema = |t: &DiffusionTrainer| -> Vec<f32> {
        t.ema()
            .values()
            .flat_map(|v| v.flatten_all().unwrap().to_vec1::<f32>().unwrap())
            .collect()
    };
    assert_eq!(ema(&resumed), ema(&whole));
}
