//! The rollout pool against the raw `mj_step` loop, on the 10-link chain and on the tasks' own
//! models (rope.xml, notebook.xml at 4 ms × 5, with their contacts).
//!
//! One batch is the MPPI shape: N = 80 rollouts × H = 10 control steps × S substeps, from the
//! model's initial state. Throughput is in physics steps/s. Per model (`<name>_rollout/…`):
//! - `raw_mj_step/1`: a bare loop of `mj_setState` + (mocap target, `mj_step`) per substep,
//!   the same physics with none of the pool's bookkeeping, on one thread;
//! - `raw_mj_step_full_state/1`: the same loop recording the full physics state after every
//!   physics step, as `mujoco.rollout` does: the cost of the peer's output against the pool's
//!   (keypoints after each control step);
//! - `rollout_pool/T`: `RolloutPool::rollout` on T threads.
//!
//! `benches/peer/run.sh` times MuJoCo's own threaded rollout on the same batches and prints the
//! side-by-side table (`cargo xtask bench` runs both).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use subdiff_benches::{BenchModel, MODELS, fan_controls};
use subdiff_dynamics::{FULL_PHYSICS_SPEC, PhysicsState, RolloutPool, Rollouts, Simulator};

const SAMPLES: usize = 80;
const HORIZON: usize = 10;

/// The raw loop over the batch; with `states`, records the full physics state after each
/// physics step into it (`[N, H·S, nstate]`).
fn raw_loop(
    sim: &mut Simulator,
    start: &PhysicsState,
    controls: &[f64],
    substeps: usize,
    mut states: Option<&mut [f64]>,
) {
    let steps = HORIZON * substeps;
    for (i, sample) in controls.chunks_exact(HORIZON * 3).enumerate() {
        sim.restore(start).unwrap();
        let data = sim.raw_mut();
        let mut target = data.mocap_pos()[0];
        for (t, u) in sample.chunks_exact(3).enumerate() {
            for j in 0..substeps {
                for (p, du) in target.iter_mut().zip(u) {
                    *p += du / substeps as f64;
                }
                data.mocap_pos_mut()[0] = target;
                data.step();
                if let Some(states) = states.as_deref_mut() {
                    let nstate = states.len() / (SAMPLES * steps);
                    let row = i * steps + t * substeps + j;
                    data.read_state_into(
                        FULL_PHYSICS_SPEC,
                        &mut states[row * nstate..(row + 1) * nstate],
                    );
                }
            }
        }
    }
}

fn model_rollouts(c: &mut Criterion, bench: &BenchModel) {
    let model = bench.load();
    let controls = fan_controls(SAMPLES, HORIZON);
    let mut sim = Simulator::new(&model).unwrap();
    let start = sim.state();
    let gripper_is_first_mocap = sim.observe().gripper == sim.raw().mocap_pos()[0];
    assert!(
        gripper_is_first_mocap,
        "{}: the raw loop drives mocap body 0",
        bench.file
    );
    let nstate = sim.raw().state(FULL_PHYSICS_SPEC).len();
    let mut states = vec![0.0; SAMPLES * HORIZON * bench.substeps * nstate];
    let mut group = c.benchmark_group(format!("{}_rollout", bench.name));
    group.throughput(Throughput::Elements(
        (SAMPLES * HORIZON * bench.substeps) as u64,
    ));

    group.bench_function(BenchmarkId::new("raw_mj_step", 1), |b| {
        b.iter(|| raw_loop(&mut sim, &start, &controls, bench.substeps, None))
    });
    group.bench_function(BenchmarkId::new("raw_mj_step_full_state", 1), |b| {
        b.iter(|| {
            raw_loop(
                &mut sim,
                &start,
                &controls,
                bench.substeps,
                Some(&mut states),
            )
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

fn rollouts(c: &mut Criterion) {
    for bench in &MODELS {
        model_rollouts(c, bench);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(6));
    targets = rollouts
}
criterion_main!(benches);
