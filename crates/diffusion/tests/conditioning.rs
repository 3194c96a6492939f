//! Scene conditioning end to end: on toy arcs whose way round only the scene tells (a ball on
//! the side not taken, the previous level not given), a diffuser with the global encoder or
//! the local one alone learns to go round the side away from the ball; its checkpoints carry
//! the encoders; a query without the scene is refused.

mod common;

use candle_core::Device;
use common::{toy_dataset_with_obstacles, toy_obstacle};
use subdiff_diffusion::{
    CloudSpec, DiffuserConfig, DiffusionTrainer, GlobalScene, LevelQuery, LocalScene,
    PointNetConfig, Sampler, SceneCnnConfig, SceneConfig, SubgoalDiffuser, TrainConfig, UnetConfig,
    VolumeSpec,
};
use subdiff_nn::AdamWConfig;
use subdiff_nn::Trainer;
use subdiff_sdf::Scene;

fn global() -> GlobalScene {
    GlobalScene {
        volume: VolumeSpec {
            min: [-1.2, -1.2, -0.3],
            max: [1.2, 1.2, 0.3],
            nodes: 9,
            truncation: 0.5,
        },
        cnn: SceneCnnConfig {
            channels: vec![4, 8],
            groups: 2,
            feature: 8,
        },
    }
}

fn local() -> LocalScene {
    LocalScene {
        truncation: 1.0,
        pointnet: PointNetConfig {
            levels: vec![subdiff_diffusion::SetAbstraction {
                centers: 3,
                radius: 0.15,
                neighbours: 3,
                widths: vec![32],
            }],
            global: vec![32, 16],
        },
        ..LocalScene::over(CloudSpec::chain(2, 5))
    }
}

fn config(scene: SceneConfig) -> TrainConfig {
    TrainConfig {
        model: DiffuserConfig {
            unet: UnetConfig {
                state_dim: 6,
                local_dim: 4,
                global_dim: 12 + scene.feature(),
                dim: 16,
                dim_mults: vec![1, 2],
                kernel: 3,
                groups: 8,
            },
            scene,
            hierarchy: vec![2, 3, 5],
            encoder_hidden: 8,
            coarse_to_fine: false,
            condition_noise: 0.05,
            ..DiffuserConfig::default()
        },
        optimizer: AdamWConfig {
            learning_rate: 2e-3,
            ..Default::default()
        },
        batch_size: 32,
        ema_decay: 0.99,
        seed: 5,
        ..TrainConfig::default()
    }
}

fn scene(side: f64) -> Scene {
    Scene::new(vec![toy_obstacle(side)]).unwrap()
}

/// The stick's start and goal.
const START: [f32; 6] = [-1.0, 0.0, 0.0, -1.0, 0.2, 0.0];
const GOAL: [f32; 6] = [1.0, 0.0, 0.0, 1.0, 0.2, 0.0];

/// `samples` chains of 3 from [`START`] to [`GOAL`] (level 1 over level 0), in the scene with
/// the ball on `side` (none: no scene given).
fn sample(
    model: &SubgoalDiffuser,
    side: Option<f64>,
    samples: usize,
) -> subdiff_diffusion::Result<Vec<Vec<Vec<f32>>>> {
    let context = side.map(|s| model.scene_context(&scene(s)).unwrap());
    let level0 = vec![START.to_vec(), GOAL.to_vec()];
    let query = LevelQuery {
        o_cur: &START,
        o_goal: &GOAL,
        previous: &level0,
        positions: &[0.0, 1.0],
        length: 3,
        scene: context.as_ref(),
        history: &[],
    };
    model.sample_level(&query, samples, Sampler::Ddim(10), 3)
}

/// Of 40 chains in the scene with the ball on `side`, those whose middle state goes round
/// above the axis.
fn above(model: &SubgoalDiffuser, side: f64) -> usize {
    let chains = sample(model, Some(side), 40).unwrap();
    chains.iter().filter(|c| c[1][1] > 0.0).count()
}

/// Trains `scene`'s encoders with the diffuser for `steps` steps and checks the way round
/// follows the ball: of 40 chains, at least `margin` more go round above with the ball below
/// than with it above. A model blind to the scene samples the same chains in both (a margin
/// of 0); one that follows the ball has a margin of 40.
fn learns_the_way_round(scene: SceneConfig, steps: usize, margin: usize, name: &str) {
    let dataset = toy_dataset_with_obstacles();
    let mut trainer =
        DiffusionTrainer::new(&config(scene), &dataset, (0..64).collect(), &Device::Cpu).unwrap();
    for _ in 0..steps {
        assert!(trainer.step().unwrap().is_finite());
    }
    let model = trainer.ema_model().unwrap();
    let (ball_below, ball_above) = (above(&model, -1.0), above(&model, 1.0));
    eprintln!("{name}: {ball_below}/40 above with the ball below, {ball_above}/40 with it above");
    assert!(
        ball_below >= ball_above + margin,
        "{name}: {ball_below}, {ball_above}: a margin of {}, not {margin}",
        ball_below as i64 - ball_above as i64
    );
}

// The margins below were measured over training seeds on both kernel levels, 2026-12-17 and
// 18 (this test's seed is 5): x86-64-v3 (AVX2, a 2-core AMD EPYC) and x86-64-v4 (AVX-512, a
// 2-core Intel Xeon). A level changes the last bits of every step, so each level's run is a
// draw like another seed's: the threshold of 30 leaves room for the spread, not for one run.
//
// Both encoders learn the scene late and suddenly: until then the chains split between the
// data's two ways round alike in either scene (equal counts, margin 0), and when that ends
// varies from seed to seed. For one seed of twelve (7) the global encoder has not started by
// 16,000 steps (a margin of 1), which this test's budget cannot wait for: that draw fails.

#[test]
fn the_global_feature_alone_tells_the_way_round() {
    // Margins at 12,000 steps: on x86-64-v3, seeds 0–11, 40 for nine (5 among them), 39, 38,
    // and 0 for seed 7; on x86-64-v4, 40 for each of seeds 0–5. At 4,000 steps (this test's
    // count before), on x86-64-v3, five seeds below 30 and seed 5 at 35.
    learns_the_way_round(
        SceneConfig {
            global: Some(global()),
            local: None,
        },
        12000,
        30,
        "global",
    );
}

#[test]
fn the_local_feature_alone_tells_the_way_round() {
    // The local feature sees the ball only while the stick passes it: it learns slower.
    // Margins at 16,000 steps: on x86-64-v3, seeds 0–9, 40 for six (5 among them), 39, 39,
    // 38, 35; on x86-64-v4, 40 for each of seeds 0–5. At 8,000 steps (this test's count
    // before), on x86-64-v3, 11 and 21 for two seeds and 33 for seed 5, whose 39 and 6 failed
    // the old bounds (≥ 36 and ≤ 4 above).
    learns_the_way_round(
        SceneConfig {
            global: None,
            local: Some(local()),
        },
        16000,
        30,
        "local",
    );
}

#[test]
fn checkpoints_carry_the_encoders_and_queries_need_the_scene() {
    let dataset = toy_dataset_with_obstacles();
    let device = Device::Cpu;
    let both = config(SceneConfig {
        global: Some(global()),
        local: Some(local()),
    });
    let ids: Vec<usize> = (0..64).collect();
    let mut whole = DiffusionTrainer::new(&both, &dataset, ids.clone(), &device).unwrap();
    let names: Vec<String> = whole.ema().keys().cloned().collect();
    assert!(names.iter().any(|n| n.starts_with("scene.global.")));
    assert!(names.iter().any(|n| n.starts_with("scene.local.")));
    let mut first = DiffusionTrainer::new(&both, &dataset, ids.clone(), &device).unwrap();
    for _ in 0..3 {
        whole.step().unwrap();
        first.step().unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    first.save(dir.path()).unwrap();
    let mut resumed = DiffusionTrainer::resume(dir.path(), (&dataset, ids), &device).unwrap();
    for _ in 0..3 {
        assert_eq!(whole.step().unwrap(), resumed.step().unwrap());
    }

    // The inference export samples what the EMA model samples, in the same scene.
    let export = dir.path().join("export");
    subdiff_diffusion::export(dir.path(), &export).unwrap();
    let loaded = SubgoalDiffuser::load(&export, &device).unwrap();
    let ema = first.ema_model().unwrap();
    assert_eq!(
        sample(&loaded, Some(1.0), 4).unwrap(),
        sample(&ema, Some(1.0), 4).unwrap()
    );
    assert_ne!(
        sample(&loaded, Some(1.0), 4).unwrap(),
        sample(&loaded, Some(-1.0), 4).unwrap()
    );
    let refused = sample(&loaded, None, 4).unwrap_err().to_string();
    assert!(refused.contains("scene context"), "{refused}");

    // A model without encoders ignores a scene it is given.
    let plain = DiffusionTrainer::new(
        &config(SceneConfig::default()),
        &dataset,
        vec![0, 1],
        &device,
    )
    .unwrap()
    .ema_model()
    .unwrap();
    assert_eq!(
        sample(&plain, Some(1.0), 4).unwrap(),
        sample(&plain, None, 4).unwrap()
    );
}

#[test]
fn checkpoints_from_before_the_encoders_load_and_a_legacy_scene_size_is_refused() {
    let dataset = toy_dataset_with_obstacles();
    let device = Device::Cpu;
    let trainer = DiffusionTrainer::new(
        &config(SceneConfig::default()),
        &dataset,
        vec![0, 1],
        &device,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    trainer.save(dir.path()).unwrap();
    let path = dir.path().join("checkpoint.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let legacy = |size: usize| {
        text.replace(
            "[config.model]\n",
            &format!("[config.model]\nscene_dim = {size}\n"),
        )
    };
    assert_ne!(legacy(0), text, "the test edits the model's config table");
    std::fs::write(&path, legacy(0)).unwrap();
    assert!(SubgoalDiffuser::load(dir.path(), &device).is_ok());
    std::fs::write(&path, legacy(3)).unwrap();
    let err = SubgoalDiffuser::load(dir.path(), &device)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("scene_dim = 3"), "{err}");
}
