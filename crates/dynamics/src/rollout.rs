//! `RolloutPool`: N control sequences `[N,H,3]` simulated from one start state, in parallel.
//!
//! Each worker thread owns one `mjData`. Every rollout begins with `mj_setState` of the full
//! start snapshot (a fraction of a microsecond, against several for `mj_copyData`), so its
//! result depends only on the start and its own controls: the same inputs give the same bits
//! whatever the thread count or the scheduling.
//!
//! Outputs go to a preallocated [`Rollouts`]: keypoints `[N,H,K,3]` and gripper positions
//! `[N,H,3]` after each control step, and per rollout its [`Divergence`] if any. A diverged
//! rollout's remaining steps hold NaN; the pool itself never panics on bad physics.

use std::sync::Mutex;

use mujoco_rs::prelude::MjData;
use rayon::prelude::*;

use crate::error::{Divergence, DynamicsError, Result};
use crate::model::{Data, Model};
use crate::observation;
use crate::state::PhysicsState;
use crate::step;

/// Preallocated outputs of [`RolloutPool::rollout`] for N rollouts of H control steps.
#[derive(Debug, Clone)]
pub struct Rollouts {
    samples: usize,
    horizon: usize,
    num_keypoints: usize,
    keypoints: Vec<f64>,
    gripper: Vec<f64>,
    divergence: Vec<Option<Divergence>>,
}

impl Rollouts {
    /// Buffers for `samples` (N) rollouts of `horizon` (H) steps with `num_keypoints` (K).
    pub fn new(samples: usize, horizon: usize, num_keypoints: usize) -> Self {
        Self {
            samples,
            horizon,
            num_keypoints,
            keypoints: vec![f64::NAN; samples * horizon * num_keypoints * 3],
            gripper: vec![f64::NAN; samples * horizon * 3],
            divergence: vec![None; samples],
        }
    }

    /// N, the number of rollouts.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// H, the control steps per rollout.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// K, the keypoints per state.
    pub fn num_keypoints(&self) -> usize {
        self.num_keypoints
    }

    /// Keypoints after each control step, `[N,H,K,3]` row-major, metres.
    pub fn keypoints(&self) -> &[f64] {
        &self.keypoints
    }

    /// Gripper positions after each control step, `[N,H,3]` row-major, metres.
    pub fn gripper(&self) -> &[f64] {
        &self.gripper
    }

    /// Per rollout, the divergence that cut it short, if any.
    pub fn divergence(&self) -> &[Option<Divergence>] {
        &self.divergence
    }

    /// The keypoints `[K*3]` of rollout `sample` after control step `step`.
    pub fn keypoints_at(&self, sample: usize, step: usize) -> &[f64] {
        let len = self.num_keypoints * 3;
        let start = (sample * self.horizon + step) * len;
        &self.keypoints[start..start + len]
    }
}

/// Evaluates batches of control sequences on a fixed pool of threads, one `mjData` each.
pub struct RolloutPool {
    model: Model,
    workers: Vec<Mutex<Data>>,
    threads: rayon::ThreadPool,
}

impl RolloutPool {
    /// A pool of `threads` workers; 0 means one per available core.
    pub fn new(model: &Model, threads: usize) -> Result<Self> {
        let threads = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("rollout-{i}"))
            .build()
            .map_err(|err| DynamicsError::ThreadPool(err.to_string()))?;
        let workers = (0..threads.current_num_threads())
            .map(|_| {
                MjData::try_new(model.shared_raw())
                    .map(Mutex::new)
                    .map_err(|err| DynamicsError::Allocation(err.to_string()))
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            model: model.clone(),
            workers,
            threads,
        })
    }

    /// The model simulated.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The number of worker threads.
    pub fn num_threads(&self) -> usize {
        self.workers.len()
    }

    /// Simulates the control sequences `controls` (`[N,H,3]` row-major, metres per step) from
    /// `start`, writing into `out` (whose N and H must match, and K the model's).
    pub fn rollout(
        &self,
        start: &PhysicsState,
        controls: &[f64],
        out: &mut Rollouts,
    ) -> Result<()> {
        let (samples, horizon) = (out.samples, out.horizon);
        check_len("controls", controls.len(), samples * horizon * 3)?;
        check_len(
            "keypoints per state",
            out.num_keypoints * 3,
            self.model.num_keypoints() * 3,
        )?;
        let kp_len = horizon * out.num_keypoints * 3;
        let Rollouts {
            keypoints,
            gripper,
            divergence,
            ..
        } = out;
        self.threads.install(|| {
            keypoints
                .par_chunks_mut(kp_len.max(1))
                .zip(gripper.par_chunks_mut((horizon * 3).max(1)))
                .zip(divergence.par_iter_mut())
                .zip(controls.par_chunks((horizon * 3).max(1)))
                .try_for_each(|(((keypoints, gripper), divergence), controls)| {
                    let worker = rayon::current_thread_index().unwrap_or(0);
                    // A worker's data is only ever locked by its own thread; a poisoned lock
                    // (a panic elsewhere) leaves data that mj_setState fully overwrites.
                    let mut data = self.workers[worker]
                        .lock()
                        .unwrap_or_else(|p| p.into_inner());
                    start.restore_into(&mut data)?;
                    *divergence = self.simulate(&mut data, controls, keypoints, gripper);
                    Ok(())
                })
        })
    }

    /// One rollout into its output slices; returns its divergence, if any, after filling
    /// the steps from the divergence on with NaN.
    fn simulate(
        &self,
        data: &mut Data,
        controls: &[f64],
        keypoints: &mut [f64],
        gripper: &mut [f64],
    ) -> Option<Divergence> {
        let kp_len = self.model.num_keypoints() * 3;
        for (step, u) in controls.chunks_exact(3).enumerate() {
            if let Err(cause) = step::advance(&self.model, data, [u[0], u[1], u[2]]) {
                keypoints[step * kp_len..].fill(f64::NAN);
                gripper[step * 3..].fill(f64::NAN);
                return Some(Divergence { step, cause });
            }
            let state_keypoints = &mut keypoints[step * kp_len..(step + 1) * kp_len];
            observation::read_into(
                &self.model,
                data,
                state_keypoints,
                &mut gripper[step * 3..step * 3 + 3],
            );
        }
        None
    }
}

fn check_len(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(DynamicsError::Shape {
            name,
            expected,
            got,
        })
    }
}
