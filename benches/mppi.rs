//! One MPPI iteration at the paper's shape (K = 80, H = 10, du = 3) on the 10-link chain.
//!
//! - `mppi_iteration/overhead`: everything but the simulation — noise, clamping, the goal-set
//!   cost over 17 subgoals (the finest level of the hierarchy) and an 8-shape SDF, weights,
//!   update, warm-start shift — scoring a fixed batch of real rollouts;
//! - `mppi_iteration/rollout_pool/T`: the full iteration, the batch simulated by the pool.
//!
//! The overhead's target is at most 5% of the rollout time of the same batch
//! (`chain_rollout/rollout_pool/T` in `rollout.rs`); `benches/peer/run.sh` prints the ratio.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use subdiff_benches::MODELS;
use subdiff_dynamics::{PhysicsState, RolloutPool, Rollouts, Simulator};
use subdiff_mppi::{ControlBatch, GoalSetConfig, GoalSetCost, Mppi, MppiConfig};
use subdiff_planner::GoalSetRollouts;
use subdiff_sdf::Scene;

/// One iteration per command, so that a command is one iteration plus the shift.
fn config() -> MppiConfig {
    MppiConfig {
        first_iterations: 1,
        iterations: 1,
        ..MppiConfig::default()
    }
}

/// A floor, a table and obstacles below the chain, so that the SDF does real work.
fn scene() -> Scene {
    Scene::from_toml_file(subdiff_benches::asset("scenes/bench_obstacles.toml")).unwrap()
}

/// 17 subgoals: the chain's keypoints lifted by 0 … 8 cm.
fn subgoals(start: &[f64]) -> Vec<Vec<f64>> {
    (0..17)
        .map(|i| {
            start
                .chunks_exact(3)
                .flat_map(|k| [k[0], k[1], k[2] + 0.005 * i as f64])
                .collect()
        })
        .collect()
}

fn iteration(c: &mut Criterion) {
    let model = MODELS[0].load();
    let sim = Simulator::new(&model).unwrap();
    let start: PhysicsState = sim.state();
    let goals = subgoals(&sim.observe().stacked_keypoints());
    let scene = scene();
    let goal_set = GoalSetConfig::default();
    let mut group = c.benchmark_group("mppi_iteration");

    // A fixed batch of real rollouts, scored again at every iteration.
    let cfg = config();
    let (k, h) = (cfg.num_samples, cfg.horizon);
    let pool = RolloutPool::new(&model, 2).unwrap();
    let mut recorded = Rollouts::new(k, h, model.num_keypoints());
    pool.rollout(&start, &subdiff_benches::fan_controls(k, h), &mut recorded)
        .unwrap();
    let cost = GoalSetCost::new(&goal_set, &goals, &scene);
    let mut replay = |_: &PhysicsState, controls: &ControlBatch<'_>, costs: &mut [f64]| {
        cost.batch_costs(
            recorded.keypoints(),
            recorded.gripper(),
            controls,
            &[0.0; 3],
            costs,
        );
    };
    let mut mppi = Mppi::new(cfg.clone()).unwrap();
    group.bench_function("overhead", |b| {
        b.iter(|| mppi.command(&start, &mut replay).unwrap())
    });

    for threads in [1, 2] {
        let pool = RolloutPool::new(&model, threads).unwrap();
        let mut mppi = Mppi::new(cfg.clone()).unwrap();
        let mut buffer = Rollouts::new(k, h, model.num_keypoints());
        let mut rollouts =
            GoalSetRollouts::new(&pool, &mut buffer, &goal_set, &goals, &scene, [0.0; 3]);
        group.bench_function(BenchmarkId::new("rollout_pool", threads), |b| {
            b.iter(|| mppi.command(&start, &mut rollouts).unwrap())
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(6));
    targets = iteration
}
criterion_main!(benches);
