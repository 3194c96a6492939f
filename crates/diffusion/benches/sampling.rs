//! Sampling latency of the default diffuser (untrained weights: the cost does not depend on
//! them): one 17-subgoal chain with DDIM-10. (The whole adaptive regeneration, the level loop
//! down the hierarchy, is the planner crate's `regeneration` benchmark.)

use candle_core::Device;
use criterion::{Criterion, criterion_group, criterion_main};
use subdiff_diffusion::{DiffuserConfig, LevelQuery, Sampler, SubgoalDiffuser, even_positions};
use subdiff_nn::{Normalizer, Params};

fn sampling(c: &mut Criterion) {
    let config = DiffuserConfig::default();
    let d = config.unet.state_dim;
    let normalizer = Normalizer::from_parts(vec![0.0; d], vec![1.0; d]);
    let model = SubgoalDiffuser::new(&config, normalizer, Params::new(0, &Device::Cpu)).unwrap();
    let (start, goal) = (vec![0.0f32; d], vec![0.1f32; d]);
    let mut group = c.benchmark_group("diffuser_sampling");
    group.sample_size(10);
    let coarse: Vec<Vec<f32>> = (0..9).map(|i| vec![0.01 * i as f32; d]).collect();
    group.bench_function("chain17_ddim10", |b| {
        b.iter(|| {
            let query = LevelQuery {
                o_cur: &start,
                o_goal: &goal,
                previous: &coarse,
                positions: &even_positions(9),
                length: 17,
                scene: None,
                history: &[],
            };
            model.sample_level(&query, 1, Sampler::Ddim(10), 1).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, sampling);
criterion_main!(benches);
