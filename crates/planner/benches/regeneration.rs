//! One regeneration of the Subgoal Diffuser's chain, the whole adaptive level loop with the
//! default sampler (DDIM-10, one chain a level), from a test pair's start to its goal, with the
//! shipped models of each task (`assets/checkpoints/<task>`; a task without them is skipped),
//! in the pair's scene (the notebook's model is scene-conditioned).

use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use subdiff_diffusion::Sampler;
use subdiff_planner::{
    DiffuserSampler, GeneratorConfig, Method, Models, Reachability, SubgoalGenerator,
};
use subdiff_tasks::{TestSet, assets_dir, task_by_name};

fn regeneration(c: &mut Criterion) {
    let mut group = c.benchmark_group("regeneration");
    group.sample_size(10);
    for name in ["rope", "notebook"] {
        let dir = assets_dir().join("checkpoints").join(name);
        let Ok(models) = Models::load(&dir, Method::SubgoalDiffuser) else {
            eprintln!(
                "regeneration/{name}: no shipped models in {}, skipped",
                dir.display()
            );
            continue;
        };
        let task = task_by_name(name).unwrap();
        let set = TestSet::read(task.test_set_path(), task.as_ref()).unwrap();
        let episode = task.episode(&set.pairs[0]).unwrap();
        let start: Vec<f32> = episode.goal_path[0].iter().map(|&v| v as f32).collect();
        let goal: Vec<f32> = episode.goal.iter().map(|&v| v as f32).collect();
        let sampler = DiffuserSampler::new(models.diffuser.unwrap(), Sampler::Ddim(10));
        let reach: Arc<dyn Reachability> = models.reachability.unwrap();
        let generator =
            SubgoalGenerator::new(Box::new(sampler), reach, GeneratorConfig::default(), 10.0)
                .unwrap();
        // A scene-conditioned model reads the episode's scene (its global feature once).
        let scene = generator.scene_context(&episode.scene).unwrap();
        let level = generator
            .generate(&start, &goal, scene.as_ref(), 0)
            .unwrap()
            .level;
        eprintln!("regeneration/{name}: stops at level {level}");
        group.bench_function(name, |b| {
            b.iter(|| {
                generator
                    .generate(&start, &goal, scene.as_ref(), 0)
                    .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, regeneration);
criterion_main!(benches);
