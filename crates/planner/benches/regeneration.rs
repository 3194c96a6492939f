//! One regeneration of the Subgoal Diffuser's chain from a test pair's start to its goal, with
//! the shipped models of each task (`assets/checkpoints/<task>`; a task without them is
//! skipped), in the pair's scene (a scene-conditioned model reads it):
//! - `regeneration/<task>`: the whole adaptive level loop with the default sampler (DDIM-10,
//!   one chain a level);
//! - `regeneration-chains/<task>/<N>`: every level of the hierarchy (the finest resolution,
//!   so that each N runs the same levels) with N chains a level, sampled as one batch through
//!   the network and one d̂ call, the one with the smallest largest d̂ kept; the U-Net's
//!   operation count of each (`TemporalUnet::step_flops`) is printed beside it.

use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use subdiff_diffusion::{Sampler, SceneContext};
use subdiff_planner::{
    DiffuserSampler, GeneratorConfig, Method, Models, Reachability, Resolution, Selection,
    SubgoalGenerator,
};
use subdiff_sdf::Scene;
use subdiff_tasks::{TestSet, assets_dir, task_by_name};

/// A task's shipped models and its first test pair: start, goal and scene.
struct Case {
    models: Models,
    start: Vec<f32>,
    goal: Vec<f32>,
    scene: Scene,
}

impl Case {
    fn load(name: &str) -> Option<Self> {
        let dir = assets_dir().join("checkpoints").join(name);
        let Ok(models) = Models::load(&dir, Method::SubgoalDiffuser) else {
            eprintln!(
                "regeneration/{name}: no shipped models in {}, skipped",
                dir.display()
            );
            return None;
        };
        let task = task_by_name(name).unwrap();
        let set = TestSet::read(task.test_set_path(), task.as_ref()).unwrap();
        let episode = task.episode(&set.pairs[0]).unwrap();
        let f32s = |state: &[f64]| state.iter().map(|&v| v as f32).collect();
        Some(Self {
            start: f32s(&episode.goal_path[0]),
            goal: f32s(&episode.goal),
            scene: episode.scene,
            models,
        })
    }

    /// The level loop over these models with `config`, and the scene made ready for it.
    fn generator(&self, config: GeneratorConfig) -> (SubgoalGenerator, Option<SceneContext>) {
        let diffuser = self.models.diffuser.clone().unwrap();
        let sampler = DiffuserSampler::new(diffuser, Sampler::Ddim(config.ddim_steps));
        let reach: Arc<dyn Reachability> = self.models.reachability.clone().unwrap();
        let generator = SubgoalGenerator::new(Box::new(sampler), reach, config, 10.0).unwrap();
        let scene = generator.scene_context(&self.scene).unwrap();
        (generator, scene)
    }
}

fn regeneration(c: &mut Criterion) {
    let cases: Vec<(&str, Case)> = ["rope", "notebook"]
        .into_iter()
        .filter_map(|name| Case::load(name).map(|case| (name, case)))
        .collect();
    let mut group = c.benchmark_group("regeneration");
    group.sample_size(10);
    for (name, case) in &cases {
        let (generator, scene) = case.generator(GeneratorConfig::default());
        let generate = || {
            generator
                .generate(&case.start, &case.goal, scene.as_ref(), 0)
                .unwrap()
        };
        eprintln!("regeneration/{name}: stops at level {}", generate().level);
        group.bench_function(*name, |b| b.iter(generate));
    }
    group.finish();

    let mut group = c.benchmark_group("regeneration-chains");
    group.sample_size(10);
    for (name, case) in &cases {
        let diffuser = case.models.diffuser.as_ref().unwrap();
        let steps = GeneratorConfig::default().ddim_steps as f64;
        for chains in [1, 4, 8] {
            // The network's work: every level's DDIM steps, a forward pass of all N chains each.
            let flops: f64 = diffuser.config().hierarchy[1..]
                .iter()
                .map(|&length| steps * diffuser.unet().step_flops(chains, length).forward)
                .sum();
            eprintln!(
                "regeneration-chains/{name}/{chains}: {:.3} GFLOP of U-Net forward passes",
                flops / 1e9
            );
            let (generator, scene) = case.generator(GeneratorConfig {
                resolution: Resolution::Fixed(usize::MAX),
                chains,
                selection: Selection::ShortestSegment,
                ..GeneratorConfig::default()
            });
            group.bench_with_input(BenchmarkId::new(*name, chains), &chains, |b, _| {
                b.iter(|| {
                    generator
                        .generate(&case.start, &case.goal, scene.as_ref(), 0)
                        .unwrap()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, regeneration);
criterion_main!(benches);
