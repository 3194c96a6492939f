//! The toy 2-D task: chains of points from (−1, 0) to (1, 0) around an obstacle at the
//! origin, half of them going round above ("left") and half below ("right"). Trained on
//! them (a few thousand steps of a small net, with the EMA weights), with both samplers:
//! - the previous level decides the way round for at least 90% of the finer chains;
//! - at least 90% of the sampled points lie within 0.1 of the data's support (the arcs' band;
//!   the arcs are 0.5 to 1 high, the two ways round at least 1 apart);
//! - with the coarse-to-fine conditioning off, the split follows the data's half and half.

use candle_core::Device;
use subdiff_diffusion::{
    DiffuserConfig, DiffusionTrainer, LevelQuery, Sampler, ScheduleConfig, SubgoalDiffuser,
    TrainConfig, UnetConfig, even_positions,
};
use subdiff_nn::AdamWConfig;

mod common;

use common::toy_dataset;
use subdiff_nn::Trainer;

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
            schedule: ScheduleConfig::default(),
            hierarchy: vec![2, 3, 5],
            encoder_hidden: 32,
            coarse_to_fine,
            condition_noise: 0.05,
            clip_denoised: 4.0,
            ..DiffuserConfig::default()
        },
        optimizer: AdamWConfig {
            learning_rate: 2e-3,
            ..Default::default()
        },
        batch_size: 32,
        steps: 4000,
        ema_decay: 0.99,
        seed: 4,
        ..TrainConfig::default()
    }
}

/// The distance from `p` to the data's support, the band of arcs y = ±h (1 − x²), h in
/// [0.5, 1], z = 0 (to its nearest point on a grid of 0.005 in x and 0.01 in h).
fn support_distance(p: &[f32]) -> f32 {
    let mut best = f32::MAX;
    for side in [-1.0f32, 1.0] {
        for h in (0..=50).map(|i| 0.5 + 0.01 * i as f32) {
            for x in (0..=400).map(|i| -1.0 + 0.005 * i as f32) {
                let y = side * h * (1.0 - x * x);
                best = best.min(((p[0] - x).powi(2) + (p[1] - y).powi(2) + p[2] * p[2]).sqrt());
            }
        }
    }
    best
}

/// Trains for `steps` steps, checks that the loss fell, and returns the EMA model.
fn trained(coarse_to_fine: bool, steps: usize) -> SubgoalDiffuser {
    trained_from(config(coarse_to_fine), steps)
}

fn trained_from(config: TrainConfig, steps: usize) -> SubgoalDiffuser {
    let coarse_to_fine = config.model.coarse_to_fine;
    let dataset = toy_dataset();
    let mut trainer =
        DiffusionTrainer::new(&config, &dataset, (0..64).collect(), &Device::Cpu).unwrap();
    let mean_loss = |trainer: &mut DiffusionTrainer| -> f32 {
        (0..20).map(|_| trainer.step().unwrap()).sum::<f32>() / 20.0
    };
    let first = mean_loss(&mut trainer);
    for _ in 40..steps {
        trainer.step().unwrap();
    }
    let last = mean_loss(&mut trainer);
    eprintln!("coarse-to-fine {coarse_to_fine}: loss {first:.3} -> {last:.3}");
    assert!(last < 0.3 * first, "loss {first} -> {last}");
    trainer.ema_model().unwrap()
}

const SAMPLES: usize = 100;
/// The stated distance of the support criterion.
const NEAR: f32 = 0.1;

/// 100 chains of 5 from (−1, 0) to (1, 0), refining a coarse chain through (0, 0.8 · side).
fn refine(model: &SubgoalDiffuser, side: f32, sampler: Sampler) -> Vec<Vec<Vec<f32>>> {
    let (start, goal) = ([-1.0f32, 0.0, 0.0], [1.0f32, 0.0, 0.0]);
    let coarse = vec![start.to_vec(), vec![0.0, 0.8 * side, 0.0], goal.to_vec()];
    let query = LevelQuery {
        o_cur: &start,
        o_goal: &goal,
        previous: &coarse,
        positions: &[0.0, 0.5, 1.0],
        length: 5,
        scene: None,
        history: &[],
    };
    let chains = model.sample_level(&query, SAMPLES, sampler, 11).unwrap();
    assert!(chains.iter().flatten().flatten().all(|v| v.is_finite()));
    chains
}

/// Chains whose inner points lie above the obstacle on the whole (y summed > 0).
fn above(chains: &[Vec<Vec<f32>>]) -> usize {
    chains
        .iter()
        .filter(|c| c[1..4].iter().map(|s| s[1]).sum::<f32>() > 0.0)
        .count()
}

/// The fraction of inner points within [`NEAR`] of the support.
fn near_support(chains: &[Vec<Vec<f32>>]) -> f64 {
    let inner: Vec<f32> = chains
        .iter()
        .flat_map(|c| c[1..4].iter().map(|p| support_distance(p)))
        .collect();
    inner.iter().filter(|&&d| d < NEAR).count() as f64 / inner.len() as f64
}

#[test]
fn the_previous_level_decides_the_way_round_and_samples_stay_on_the_data() {
    let model = trained(true, 4000);
    for sampler in [Sampler::Ddim(10), Sampler::Ddpm] {
        for (side, label) in [(1.0f32, "above"), (-1.0, "below")] {
            let chains = refine(&model, side, sampler);
            let agree = if side > 0.0 {
                above(&chains)
            } else {
                SAMPLES - above(&chains)
            };
            assert!(
                agree >= 90,
                "{sampler:?}, conditioned {label}: {agree} of {SAMPLES} chains go {label}"
            );
            let near = near_support(&chains);
            eprintln!("{sampler:?}, {label}: {agree} of {SAMPLES} follow, {near:.2} near the data");
            assert!(
                near >= 0.9,
                "{sampler:?}, {label}: {near:.2} of the points within {NEAR} of the data"
            );
        }
    }
    // Down the whole hierarchy (2 → 3 → 5), the finer level keeps the coarse level's side.
    let (start, goal) = ([-1.0f32, 0.0, 0.0], [1.0f32, 0.0, 0.0]);
    let mut consistent = 0;
    for seed in 0..20 {
        // The level loop of the planner crate, with even positions: each level refines the
        // one before.
        let mut levels = vec![vec![start.to_vec(), goal.to_vec()]];
        for (l, &length) in model.config().hierarchy.iter().enumerate().skip(1) {
            let previous = levels[l - 1].clone();
            let query = LevelQuery {
                o_cur: &start,
                o_goal: &goal,
                previous: &previous,
                positions: &even_positions(previous.len()),
                length,
                scene: None,
                history: &[],
            };
            let seed = seed * 10 + l as u64;
            levels.push(
                model
                    .sample_level(&query, 1, Sampler::Ddim(10), seed)
                    .unwrap()
                    .remove(0),
            );
        }
        let lengths: Vec<usize> = levels.iter().map(Vec::len).collect();
        assert_eq!(lengths, [2, 3, 5]);
        for level in &levels {
            assert_eq!(level[0], start.to_vec());
            assert_eq!(level[level.len() - 1], goal.to_vec());
        }
        let fine: f32 = levels[2][1..4].iter().map(|s| s[1]).sum();
        consistent += usize::from(levels[1][1][1].signum() == fine.signum());
    }
    assert!(
        consistent >= 18,
        "{consistent} of 20 hierarchies keep their side"
    );
}

#[test]
fn without_coarse_to_fine_the_split_follows_the_data() {
    let model = trained(false, 3000);
    for sampler in [Sampler::Ddim(10), Sampler::Ddpm] {
        // The coarse chain goes above; without the conditioning it must not matter.
        let chains = refine(&model, 1.0, sampler);
        let share = above(&chains);
        eprintln!("{sampler:?}, no coarse-to-fine: {share} of {SAMPLES} above");
        assert!(
            (30..=70).contains(&share),
            "{sampler:?}: {share} of {SAMPLES} go above, the data half"
        );
    }
    let near = near_support(&refine(&model, 1.0, Sampler::Ddpm));
    eprintln!("DDPM, no coarse-to-fine: {near:.2} near the data");
    assert!(near >= 0.9, "DDPM: {near:.2} of the points near the data");
}

#[test]
fn with_a_history_the_given_states_decide_the_way_round() {
    // Without the coarse level, only the states given before o_cur tell the way round.
    let mut config = config(false);
    config.model.history = true;
    let model = trained_from(config, 5000);
    let (start, goal) = ([-1.0f32, 0.0, 0.0], [1.0f32, 0.0, 0.0]);
    let coarse = vec![start.to_vec(), vec![0.0, 0.0, 0.0], goal.to_vec()];
    for side in [1.0f32, -1.0] {
        // The arcs' second slot of five: x = −0.5, y = side · h · 0.75 at h = 0.75.
        let o_cur = [-0.5f32, side * 0.5625, 0.0];
        let history = vec![start.to_vec()];
        let query = LevelQuery {
            o_cur: &o_cur,
            o_goal: &goal,
            previous: &coarse,
            positions: &[0.0, 0.5, 1.0],
            length: 5,
            scene: None,
            history: &history,
        };
        let chains = model
            .sample_level(&query, SAMPLES, Sampler::Ddim(10), 5)
            .unwrap();
        assert!(
            chains
                .iter()
                .all(|c| c.len() == 4 && c[0] == o_cur.to_vec())
        );
        let same_side = chains
            .iter()
            .filter(|c| c[1..3].iter().map(|s| s[1]).sum::<f32>() * side > 0.0)
            .count();
        eprintln!("history on side {side}: {same_side} of {SAMPLES} keep it");
        assert!(same_side >= 90, "{same_side} of {SAMPLES} keep the side");
    }
    // A history longer than the chain can hold is one clear error.
    let long = vec![start.to_vec(); 3];
    let query = LevelQuery {
        o_cur: &start,
        o_goal: &goal,
        previous: &coarse,
        positions: &[0.0, 0.5, 1.0],
        length: 5,
        scene: None,
        history: &long,
    };
    let err = model
        .sample_level(&query, 1, Sampler::Ddim(10), 0)
        .unwrap_err();
    assert!(
        err.to_string().contains("cannot hold 3 history states"),
        "{err}"
    );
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
    // Loaded for inference, the checkpoint gives the EMA weights.
    let loaded = SubgoalDiffuser::load(dir.path(), &device).unwrap();
    assert_eq!(
        loaded.unet().params().flat_values().unwrap(),
        first
            .ema_model()
            .unwrap()
            .unet()
            .params()
            .flat_values()
            .unwrap()
    );
    assert_ne!(
        loaded.unet().params().flat_values().unwrap(),
        weights(&first)
    );
    assert_eq!(loaded.normalizer(), first.model().normalizer());
    let mut resumed =
        DiffusionTrainer::resume(dir.path(), (&dataset, (0..64).collect()), &device).unwrap();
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
    // The averages are plain values, not nodes of a growing graph.
    for trainer in [&whole, &resumed] {
        assert!(trainer.ema().values().all(|t| !t.track_op()));
    }
}
