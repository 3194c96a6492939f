//! The receding-horizon ablation's source: the finest level's 17 slots over the episode's
//! 200 steps, the chain shrinking as the slots pass; and the factory refusing a diffuser
//! trained without a history.

use std::sync::Arc;

use candle_core::Device;
use subdiff_diffusion::{DiffuserConfig, Sampler, SubgoalDiffuser, UnetConfig};
use subdiff_nn::{Normalizer, Params};
use subdiff_planner::{Method, Models, PlannerConfig, RecedingHorizon, Resolution, SubgoalSource};
use subdiff_tasks::{RopeTask, Task, TestSet};

use crate::Proportional;

/// An untrained diffuser of the rope's states over hierarchy (2, 17).
fn diffuser(history: bool) -> Arc<SubgoalDiffuser> {
    diffuser_over(vec![2, 17], history)
}

/// An untrained diffuser of the rope's states over `hierarchy`.
fn diffuser_over(hierarchy: Vec<usize>, history: bool) -> Arc<SubgoalDiffuser> {
    let d = 30;
    let config = DiffuserConfig {
        unet: UnetConfig {
            state_dim: d,
            global_dim: 2 * d,
            dim: 8,
            dim_mults: vec![1, 2],
            groups: 4,
            ..UnetConfig::default()
        },
        hierarchy,
        history,
        ..DiffuserConfig::default()
    };
    let normalizer = Normalizer::from_parts(vec![0.0; d], vec![0.1; d]);
    let params = Params::new(0, &Device::Cpu);
    Arc::new(SubgoalDiffuser::new(&config, normalizer, params).unwrap())
}

#[test]
fn the_chain_spans_the_slots_still_ahead_and_the_goal_alone_once_they_have_passed() {
    let task = RopeTask::new().unwrap();
    let set = TestSet::read(task.test_set_path(), &task).unwrap();
    let episode = task.episode(&set.pairs[0]).unwrap();
    assert_eq!(episode.limit, 200);
    let mut source = RecedingHorizon::new(
        diffuser(true),
        Arc::new(Proportional(100.0)),
        Sampler::Ddim(2),
        Resolution::Adaptive,
        10.0,
    )
    .unwrap();
    source.reset(&episode).unwrap();
    // Slots at steps 0, 12.5, 25, …: observed at steps 0, 13, 25, 38, …
    let observed = |t: usize| -> Vec<f64> { (0..30).map(|i| 0.001 * (t + i) as f64).collect() };
    let mut lengths = Vec::new();
    for t in 0..200 {
        source.observe(&observed(t), t);
        if t % 10 == 0 {
            let generation = source.generate(&observed(t), t as u64).unwrap();
            assert_eq!(generation.chain.last().unwrap(), &episode.goal);
            assert!(generation.max_distance > 0.0);
            lengths.push(generation.chain.len());
        }
    }
    // 16 subgoals after o_cur at step 0; one fewer for each slot passed before the step (at
    // step 100 the 8 at 0 … 88, slot 8 being o_cur's); the goal alone from step 190.
    assert_eq!(lengths[..3], [16, 15, 14]);
    assert_eq!(lengths[10], 8);
    assert_eq!(lengths[19], 1);
    assert!(lengths.windows(2).all(|w| w[1] <= w[0]), "{lengths:?}");

    // A model trained without a history cannot be asked for one.
    let mut config = PlannerConfig::default();
    config.generator.receding_horizon = true;
    let models = Models {
        diffuser: Some(diffuser(false)),
        ..Models::default()
    };
    let reach = subdiff_reachability::ReachabilityModel::new(
        &subdiff_reachability::ReachabilityConfig::default(),
        Normalizer::from_parts(vec![0.0; 30], vec![0.1; 30]),
        &Device::Cpu,
    )
    .unwrap();
    let models = Models {
        reachability: Some(Arc::new(reach)),
        ..models
    };
    let err = Method::SubgoalDiffuser
        .planner(task.model(), &config, &models, 1)
        .err()
        .unwrap();
    assert!(err.to_string().contains("trained with a history"), "{err}");
}

#[test]
fn over_a_hierarchy_each_level_spans_its_own_slots_and_the_loop_stops_as_the_resolution_says() {
    let task = RopeTask::new().unwrap();
    let set = TestSet::read(task.test_set_path(), &task).unwrap();
    let episode = task.episode(&set.pairs[0]).unwrap();
    let observed = |t: usize| -> Vec<f64> { (0..30).map(|i| 0.001 * (t + i) as f64).collect() };
    // (subgoals, level) at steps 0, 30 and 190 of the episode's 200.
    let run = |resolution: Resolution, threshold: f64| {
        let mut source = RecedingHorizon::new(
            diffuser_over(vec![2, 3, 5, 9], true),
            Arc::new(Proportional(100.0)),
            Sampler::Ddim(2),
            resolution,
            threshold,
        )
        .unwrap();
        source.reset(&episode).unwrap();
        let mut out = Vec::new();
        for t in 0..=190 {
            source.observe(&observed(t), t);
            if [0, 30, 190].contains(&t) {
                let generation = source.generate(&observed(t), 7).unwrap();
                assert_eq!(generation.chain.last().unwrap(), &episode.goal);
                out.push((generation.chain.len(), generation.level));
            }
        }
        out
    };
    // The finest level's 9 slots at steps 0, 25, 50, …: 8 subgoals after o_cur at step 0, 6
    // once the slots at 0 and 25 have passed, the goal alone once all but the goal's have.
    assert_eq!(run(Resolution::Fixed(3), 10.0), [(8, 3), (6, 3), (1, 3)]);
    // Every segment within reach at level 1 (slots at 0, 100, 200): its middle at step 0;
    // once the slot at 0 has passed, o_cur takes the middle's.
    assert_eq!(run(Resolution::Adaptive, 1e9), [(2, 1), (1, 1), (1, 1)]);
    // Nothing within reach: the loop goes to the finest level.
    assert_eq!(run(Resolution::Adaptive, 1e-9), [(8, 3), (6, 3), (1, 3)]);
}
