//! Bad configs, checkpoints and queries give one clear error naming the problem.

mod common;

use candle_core::{Device, Tensor};
use common::toy_dataset;
use subdiff_diffusion::{
    DiffuserConfig, DiffusionError, DiffusionTrainer, LevelQuery, Sampler, ScheduleConfig,
    TrainConfig, UnetConfig,
};
use subdiff_nn::Trainer;
use subdiff_nn::checkpoint;

/// A tiny diffuser for the toy dataset (3 coordinates a state).
fn tiny() -> TrainConfig {
    TrainConfig {
        model: DiffuserConfig {
            unet: UnetConfig {
                state_dim: 3,
                local_dim: 4,
                global_dim: 6,
                dim: 8,
                dim_mults: vec![1, 2],
                kernel: 3,
                groups: 4,
            },
            schedule: ScheduleConfig {
                steps: 10,
                ..Default::default()
            },
            hierarchy: vec![2, 3, 5],
            encoder_hidden: 8,
            ..Default::default()
        },
        batch_size: 4,
        ..Default::default()
    }
}

fn config_error(config: &DiffuserConfig) -> String {
    match config.validate() {
        Err(DiffusionError::Config(message)) => message,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn bad_configs_say_what_is_wrong() {
    let good = tiny().model;
    assert!(good.validate().is_ok());
    let mut c = good.clone();
    c.unet.global_dim = 7;
    assert!(config_error(&c).contains("global_dim is 7"));
    let mut c = good.clone();
    c.hierarchy = vec![3, 5];
    assert!(config_error(&c).contains("hierarchy"));
    let mut c = good.clone();
    c.hierarchy = vec![2, 5, 5];
    assert!(config_error(&c).contains("hierarchy"));
    let mut c = good.clone();
    c.unet.kernel = 4;
    assert!(config_error(&c).contains("kernel must be odd"));
    let mut c = good.clone();
    c.unet.groups = 3;
    assert!(config_error(&c).contains("groups"));
    let mut c = good.clone();
    c.schedule.steps = 0;
    assert!(config_error(&c).contains("steps (K)"));
    let mut c = good.clone();
    c.schedule.max_beta = 1.0;
    assert!(config_error(&c).contains("max_beta"));
    let mut c = good.clone();
    c.condition_noise = f64::NAN;
    assert!(config_error(&c).contains("condition_noise"));
    // The training config: zero sizes and NaN rates are refused before any step.
    let dataset = toy_dataset();
    let refused = |config: &TrainConfig| -> String {
        let err = config.validate().expect_err("a bad training config");
        let from_trainer = DiffusionTrainer::new(config, &dataset, vec![0, 1], &Device::Cpu)
            .err()
            .expect("the trainer refuses it too");
        assert_eq!(err.to_string(), from_trainer.to_string());
        err.to_string()
    };
    assert!(
        refused(&TrainConfig {
            batch_size: 0,
            ..tiny()
        })
        .contains("batch_size")
    );
    assert!(
        refused(&TrainConfig {
            ema_decay: 1.5,
            ..tiny()
        })
        .contains("ema_decay")
    );
    let mut c = tiny();
    c.optimizer.learning_rate = f64::NAN;
    assert!(refused(&c).contains("learning_rate"));
    let mut c = tiny();
    c.model.hierarchy = vec![2, 3, 500];
    let err = DiffusionTrainer::new(&c, &dataset, vec![0, 1], &Device::Cpu)
        .err()
        .expect("chains longer than the trajectories");
    assert!(
        err.to_string().contains("finest level's 500 states"),
        "{err}"
    );
    let err = DiffusionTrainer::new(&tiny(), &dataset, vec![], &Device::Cpu)
        .err()
        .expect("no training trajectory");
    assert!(err.to_string().contains("at least one"), "{err}");
    // TOML: unknown keys are refused by name, not ignored.
    let err = toml::from_str::<TrainConfig>("batch_size = 8\nbatchsize = 9\n").unwrap_err();
    assert!(err.to_string().contains("batchsize"), "{err}");
    let err = toml::from_str::<TrainConfig>("[model.unet]\ndim = \"wide\"\n").unwrap_err();
    assert!(err.to_string().contains("dim"), "{err}");
    // The trainer refuses a model whose state size is not the dataset's.
    let mut wrong = tiny();
    wrong.model.unet.state_dim = 4;
    wrong.model.unet.global_dim = 8;
    let err = DiffusionTrainer::new(&wrong, &dataset, vec![0, 1], &Device::Cpu)
        .err()
        .expect("a state-size mismatch");
    assert!(err.to_string().contains("state_dim 4"), "{err}");
}

#[test]
fn bad_checkpoints_name_the_folder_and_the_problem() {
    let dataset = toy_dataset();
    let device = Device::Cpu;
    let ids: Vec<usize> = (0..64).collect();
    let dir = tempfile::tempdir().unwrap();
    let mut trainer = DiffusionTrainer::new(&tiny(), &dataset, ids.clone(), &device).unwrap();
    trainer.step().unwrap();
    trainer.save(dir.path()).unwrap();
    assert!(DiffusionTrainer::resume(dir.path(), (&dataset, ids.clone()), &device).is_ok());
    let resume_error = |dir: &std::path::Path| -> String {
        match DiffusionTrainer::resume(dir, (&dataset, ids.clone()), &device) {
            Ok(_) => panic!("{} resumed", dir.display()),
            Err(err) => {
                eprintln!("{err}");
                err.to_string()
            }
        }
    };

    // No checkpoint at all.
    let empty = tempfile::tempdir().unwrap();
    let err = resume_error(empty.path());
    assert!(err.contains(&empty.path().display().to_string()), "{err}");

    // A checkpoint of another model kind.
    let other = tempfile::tempdir().unwrap();
    let w = Tensor::zeros(2, candle_core::DType::F32, &device).unwrap();
    checkpoint::save(
        other.path(),
        "reachability",
        1,
        toml::Table::new(),
        None,
        &[("w".into(), w)],
    )
    .unwrap();
    let err = resume_error(other.path());
    assert!(err.contains("reachability"), "{err}");

    // A config that no longer matches the weights (another width).
    let toml_path = dir.path().join("checkpoint.toml");
    let text = std::fs::read_to_string(&toml_path).unwrap();
    std::fs::write(&toml_path, text.replace("dim = 8", "dim = 16")).unwrap();
    let err = resume_error(dir.path());
    assert!(err.contains("shape"), "{err}");

    // A config that does not parse as a training config.
    std::fs::write(
        &toml_path,
        text.replace("batch_size = 4", "batch_size = \"four\""),
    )
    .unwrap();
    let err = resume_error(dir.path());
    assert!(err.contains("config"), "{err}");

    // A checkpoint whose schedule has no steps: refused when loaded, not a panic in sampling.
    std::fs::write(&toml_path, text.replace("steps = 10", "steps = 0")).unwrap();
    let err = resume_error(dir.path());
    assert!(err.contains("steps (K)"), "{err}");
    let err = subdiff_diffusion::SubgoalDiffuser::load(dir.path(), &device)
        .err()
        .expect("a schedule of no steps");
    assert!(err.to_string().contains("steps (K)"), "{err}");

    // A truncated tensor file.
    std::fs::write(&toml_path, &text).unwrap();
    let tensors = dir.path().join("tensors.safetensors");
    let bytes = std::fs::read(&tensors).unwrap();
    std::fs::write(&tensors, &bytes[..bytes.len() / 2]).unwrap();
    let err = resume_error(dir.path());
    assert!(err.contains("tensors.safetensors"), "{err}");
}

#[test]
fn malformed_queries_are_refused() {
    let dataset = toy_dataset();
    let model = DiffusionTrainer::new(&tiny(), &dataset, (0..64).collect(), &Device::Cpu)
        .unwrap()
        .ema_model()
        .unwrap();
    let (start, goal) = ([-1.0f32, 0.0, 0.0], [1.0f32, 0.0, 0.0]);
    let coarse = vec![start.to_vec(), vec![0.0, 0.5, 0.0], goal.to_vec()];
    let mut bad = LevelQuery {
        o_cur: &start,
        o_goal: &goal,
        previous: &coarse,
        positions: &[0.0, 0.5, 1.0],
        length: 1,
        scene: None,
        history: &[],
    };
    assert!(model.sample_level(&bad, 2, Sampler::Ddpm, 3).is_err());
    let wrong_state = [vec![0.0f32; 4], vec![0.0; 3]];
    bad.length = 5;
    bad.previous = &wrong_state;
    assert!(model.sample_level(&bad, 2, Sampler::Ddpm, 3).is_err());
    bad.previous = &coarse;
    assert!(model.sample_level(&bad, 2, Sampler::Ddpm, 3).is_ok());
}
