//! The rollout pool against the raw `mj_step` loop, on the 10-link chain.
//!
//! One batch is the MPPI shape: N = 80 rollouts × H = 10 control steps × 10 substeps
//! = 8,000 physics steps, from the model's initial state. Throughput is in physics steps/s.
//! - `raw_mj_step/1`: a bare loop of `mj_setState` + (mocap target, `mj_step`) per substep,
//!   the same physics with none of the pool's bookkeeping, on one thread;
//! - `rollout_pool/T`: `RolloutPool::rollout` on T threads.
//!
//! `benches/peer/run.sh` times MuJoCo's own threaded rollout on the same batch and prints the
//! side-by-side table (`cargo xtask bench` runs both).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use subdiff_benches::{asset, fan_controls};
use subdiff_dynamics::{ControlConfig, Model, RolloutPool, Rollouts, Simulator};

const SAMPLES: usize = 80;
const HORIZON: usize = 10;

fn rollouts(c: &mut Criterion) {
    let model = Model::from_xml_path(asset("models/chain.xml"), ControlConfig::default()).unwrap();
    let substeps = model.control().substeps;
    let controls = fan_controls(SAMPLES, HORIZON);
    let mut sim = Simulator::new(&model).unwrap();
    let start = sim.state();
    let mut group = c.benchmark_group("chain_rollout");
    group.throughput(Throughput::Elements((SAMPLES * HORIZON * substeps) as u64));

    group.bench_function(BenchmarkId::new("raw_mj_step", 1), |b| {
        b.iter(|| {
            for sample in controls.chunks_exact(HORIZON * 3) {
                sim.restore(&start).unwrap();
                let data = sim.raw_mut();
                let mut target = data.mocap_pos()[0];
                for u in sample.chunks_exact(3) {
                    for _ in 0..substeps {
                        for (p, du) in target.iter_mut().zip(u) {
                            *p += du / substeps as f64;
                        }
                        data.mocap_pos_mut()[0] = target;
                        data.step();
                    }
                }
            }
        })
    });

    let mut out = Rollouts::new(SAMPLES, HORIZON, model.num_keypoints());
    for threads in [1, 2] {
        let pool = RolloutPool::new(&model, threads).unwrap();
        group.bench_function(BenchmarkId::new("rollout_pool", threads), |b| {
            b.iter(|| pool.rollout(&start, &controls, &mut out).unwrap())
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(6));
    targets = rollouts
}
criterion_main!(benches);
