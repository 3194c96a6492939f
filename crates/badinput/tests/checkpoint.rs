//! The checkpoint loaders (`SubgoalDiffuser::load`, `ReachabilityModel::load`, through
//! `subdiff_nn::checkpoint`) on bad `checkpoint.toml` and `tensors.safetensors` files: a clear
//! error naming the checkpoint, never a panic.

mod common;

use std::path::Path;

use candle_core::Device;
use subdiff_badinput::{cases, feed};
use subdiff_diffusion::{
    DiffuserConfig, DiffusionTrainer, ScheduleConfig, SubgoalDiffuser, TrainConfig, UnetConfig,
};
use subdiff_nn::Trainer;
use subdiff_reachability::{ReachabilityConfig, ReachabilityModel, ReachabilityTrainer, split};

/// Feeds the bad versions of each file of the checkpoint in `dir` to `load`.
fn suite(name: &str, dir: &Path, seed: u64, load: impl Fn(&Path) -> Result<(), String>) {
    for (i, file) in ["checkpoint.toml", "tensors.safetensors"]
        .into_iter()
        .enumerate()
    {
        let valid = std::fs::read(dir.join(file)).unwrap();
        let tally = feed(
            dir,
            file,
            cases(
                &valid,
                &common::other_kinds(),
                common::CASES,
                seed + i as u64,
            ),
            |_| load(dir),
        );
        std::fs::write(dir.join(file), &valid).unwrap();
        let tally = tally.unwrap_or_else(|failure| panic!("{name} {file}: {failure}"));
        common::report(&format!("{name} checkpoint, {file}"), &tally);
    }
    assert!(load(dir).is_ok(), "the valid checkpoint loads again");
}

#[test]
fn bad_checkpoints_are_refused_by_name_and_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let dataset = common::small_dataset(&dir.path().join("data.safetensors"));
    let device = Device::Cpu;

    let reachability = ReachabilityConfig {
        hidden: 16,
        layers: 1,
        batch_size: 8,
        ..ReachabilityConfig::default()
    };
    let reach_dir = dir.path().join("reachability");
    let mut trainer = ReachabilityTrainer::new(&reachability, &dataset, &device).unwrap();
    trainer.step().unwrap();
    trainer.save(&reach_dir).unwrap();
    suite("reachability", &reach_dir, 21, |dir| {
        ReachabilityModel::load(dir, &device)
            .map(drop)
            .map_err(|e| e.to_string())
    });

    let d = dataset.num_keypoints() * 3;
    let diffusion = TrainConfig {
        model: DiffuserConfig {
            unet: UnetConfig {
                state_dim: d,
                local_dim: 4,
                global_dim: 2 * d,
                dim: 8,
                dim_mults: vec![1, 2],
                kernel: 3,
                groups: 4,
            },
            schedule: ScheduleConfig {
                steps: 5,
                ..ScheduleConfig::default()
            },
            hierarchy: vec![2, 3, 5],
            encoder_hidden: 8,
            ..DiffuserConfig::default()
        },
        batch_size: 2,
        ..TrainConfig::default()
    };
    let diffuser_dir = dir.path().join("diffuser");
    let ids = split(&dataset, reachability.holdout_every, false);
    let mut trainer = DiffusionTrainer::new(&diffusion, &dataset, ids, &device).unwrap();
    trainer.step().unwrap();
    trainer.save(&diffuser_dir).unwrap();
    suite("diffuser", &diffuser_dir, 31, |dir| {
        SubgoalDiffuser::load(dir, &device)
            .map(drop)
            .map_err(|e| e.to_string())
    });
}
