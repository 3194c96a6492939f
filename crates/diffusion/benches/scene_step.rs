//! The notebook diffuser's whole training step (`DiffusionTrainer::step`: the level batch,
//! the scene features, the loss, backward, AdamW and the EMA), plain and with both scene
//! encoders (the 3-D CNN over the SDF volume and PointNet++ over the cover's cloud, as
//! `subdiff train --task notebook --scene both` sets them), at 1 and 2 threads
//! (`notebook_train/<plain|both>/<threads>`); and the encoders alone, forward and backward of
//! a batch of 32 (`scene_encoders/<cnn|pointnet>/<threads>`), the rows
//! `benches/peer/scene_encoders.py` times in PyTorch.
//!
//! The data are synthetic but shaped like the notebook's: 64 trajectories of 100 steps, ten
//! keypoints each (two covers of five) drifting over the table, five boxes per trajectory at
//! random places. After criterion's warm-up every trajectory's volume is cached, as in a long
//! training run. Last, the two steps side by side: taken in turn, the best of 25 each, and
//! their ratio.

use candle_core::{Device, Tensor};
use criterion::{BenchmarkId, Criterion, criterion_group};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use subdiff_dataset::{Dataset, DatasetMeta, Trajectory};
use subdiff_diffusion::{
    CloudSpec, DiffusionTrainer, GlobalScene, LocalScene, PointNet, PointNetConfig, SceneCnn,
    SceneCnnConfig, SceneConfig, SceneVolume, TrainConfig, VolumeSpec, gaussian,
};
use subdiff_nn::Params;
use subdiff_nn::Trainer;
use subdiff_sdf::{Pose, Shape};

const HORIZON: usize = 100;
const TRAJECTORIES: u64 = 64;
const BATCH: usize = 32;

/// The notebook's workspace, the global encoder's grid box (`subdiff train --scene both`).
const WORKSPACE: ([f64; 3], [f64; 3]) = ([-0.45, -0.45, 0.005], [0.75, 0.45, 0.7]);

/// The notebook's cloud: each cover's four corners.
fn cloud() -> CloudSpec {
    CloudSpec {
        quads: vec![[0, 1, 2, 3], [5, 6, 7, 8]],
        ..CloudSpec::default()
    }
}

/// Five boxes at random places over the workspace.
fn boxes(rng: &mut ChaCha8Rng) -> Vec<Shape> {
    (0..5)
        .map(|_| Shape::Box {
            pose: Pose {
                position: [
                    rng.random_range(-0.3..0.6),
                    rng.random_range(-0.35..0.35),
                    rng.random_range(0.05..0.4),
                ],
                ..Pose::default()
            },
            half_extents: [0.05, 0.04, 0.06],
        })
        .collect()
}

/// Notebook-shaped trajectories: a rigid 20 × 15 cm cover pair (A's corners k0–k3 and centre
/// k4, B's k5–k9) drifting by a random walk.
fn dataset() -> Dataset {
    let meta = DatasetMeta {
        task: "notebook".into(),
        timestep: 0.004,
        substeps: 5,
        seed: 0,
        keypoint_names: (0..10).map(|k| format!("k{k}")).collect(),
        model: None,
        policy: None,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut dataset = Dataset::new(meta, HORIZON, 5).unwrap();
    let corners = [
        [0.0, 0.0],
        [0.0, 0.2],
        [0.15, 0.2],
        [0.15, 0.0],
        [0.075, 0.1],
    ];
    for id in 0..TRAJECTORIES {
        let mut origin = [
            rng.random_range(-0.2..0.4),
            rng.random_range(-0.2..0.2),
            0.3,
        ];
        let mut keypoints = Vec::with_capacity((HORIZON + 1) * 30);
        for _ in 0..=HORIZON {
            for side in [1.0, -1.0] {
                for [x, y] in corners {
                    keypoints.extend([origin[0] + side * x, origin[1] + y, origin[2]]);
                }
            }
            for o in &mut origin {
                *o += rng.random_range(-0.005..0.005);
            }
        }
        let trajectory = Trajectory {
            id,
            keypoints,
            gripper: vec![0.0; (HORIZON + 1) * 3],
            actions: vec![0.0; HORIZON * 3],
            obstacles: boxes(&mut rng),
        };
        dataset.push(&trajectory).unwrap();
    }
    dataset
}

/// The notebook's training config, plain or with both encoders.
fn config(scene: bool) -> TrainConfig {
    let mut config = TrainConfig {
        batch_size: BATCH,
        ..TrainConfig::default()
    };
    config.model.unet.state_dim = 30;
    if scene {
        let (min, max) = WORKSPACE;
        config.model.scene = SceneConfig {
            global: Some(GlobalScene {
                volume: VolumeSpec::over(min, max),
                cnn: SceneCnnConfig::default(),
            }),
            local: Some(LocalScene::over(cloud())),
        };
    }
    config.model.unet.global_dim = 60 + config.model.scene.feature();
    config
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn notebook_train(c: &mut Criterion) {
    let data = dataset();
    let mut group = c.benchmark_group("notebook_train");
    group.sample_size(20);
    for (name, scene) in [("plain", false), ("both", true)] {
        let mut trainer = DiffusionTrainer::new(
            &config(scene),
            &data,
            (0..TRAJECTORIES as usize).collect(),
            &Device::Cpu,
        )
        .unwrap();
        for threads in [1, 2] {
            let pool = pool(threads);
            group.bench_function(BenchmarkId::new(name, threads), |b| {
                pool.install(|| b.iter(|| trainer.step().unwrap()))
            });
        }
    }
    group.finish();
}

fn scene_encoders(c: &mut Criterion) {
    let device = Device::Cpu;
    let data = dataset();
    let mut params = Params::new(0, &device);
    let cnn = SceneCnn::new(&SceneCnnConfig::default(), &mut params, "cnn").unwrap();
    let pointnet = PointNet::new(&PointNetConfig::default(), 1, &mut params, "pointnet").unwrap();
    let (min, max) = WORKSPACE;
    let spec = VolumeSpec::over(min, max);
    let volumes: Vec<SceneVolume> = (0..BATCH)
        .map(|i| SceneVolume::new(&data.scene(i), &spec).unwrap())
        .collect();
    let [x, y, z] = volumes[0].dims;
    let values: Vec<f32> = volumes.iter().flat_map(|v| v.values.clone()).collect();
    let volumes = Tensor::from_vec(values, (BATCH, 1, x, y, z), &device).unwrap();
    let clouds: Vec<Vec<[f32; 3]>> = (0..BATCH)
        .map(|i| cloud().points(data.state(i, 0)))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let features = gaussian(&[BATCH, clouds[0].len(), 1], &mut rng, &device).unwrap();
    let mut group = c.benchmark_group("scene_encoders");
    group.sample_size(20);
    for threads in [1, 2] {
        let pool = pool(threads);
        group.bench_function(BenchmarkId::new("cnn", threads), |b| {
            pool.install(|| {
                b.iter(|| {
                    let loss = cnn.forward(&volumes).unwrap().sqr().unwrap().mean_all();
                    drop(loss.unwrap().backward().unwrap())
                })
            })
        });
        group.bench_function(BenchmarkId::new("pointnet", threads), |b| {
            pool.install(|| {
                b.iter(|| {
                    let out = pointnet.forward(&clouds, &features).unwrap();
                    let loss = out.sqr().unwrap().mean_all().unwrap();
                    drop(loss.backward().unwrap())
                })
            })
        });
    }
    group.finish();
}

/// The two steps side by side: alternately, at each thread count, the best of 25 steps each
/// (this machine's speed moves between criterion's rows; the best of steps taken in turn is the
/// ratio's fairest reading).
fn side_by_side() {
    let data = dataset();
    let ids: Vec<usize> = (0..TRAJECTORIES as usize).collect();
    let mut trainers = [false, true].map(|scene| {
        DiffusionTrainer::new(&config(scene), &data, ids.clone(), &Device::Cpu).unwrap()
    });
    for threads in [1, 2] {
        let mut best = [f64::MAX; 2];
        pool(threads).install(|| {
            for round in 0..30 {
                for (best, trainer) in best.iter_mut().zip(&mut trainers) {
                    let began = std::time::Instant::now();
                    trainer.step().unwrap();
                    // The first five rounds warm up (and fill the volume cache).
                    if round >= 5 {
                        *best = best.min(began.elapsed().as_secs_f64());
                    }
                }
            }
        });
        println!(
            "notebook_train side by side, {threads} thread(s): plain {:.1} ms, both encoders \
             {:.1} ms, {:.2}× (best of 25 steps each, taken in turn)",
            best[0] * 1e3,
            best[1] * 1e3,
            best[1] / best[0]
        );
    }
}

criterion_group!(benches, notebook_train, scene_encoders);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    // Side by side too, unless a filter (criterion's one positional argument) leaves the
    // training step out.
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    if filter.is_none_or(|f| "notebook_train".contains(&f) || f.contains("notebook_train")) {
        side_by_side();
    }
}
