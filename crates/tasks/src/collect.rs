//! Collecting a dataset with the random policy: in parallel, in chunks that survive an
//! interruption, by shard.
//!
//! The run's trajectories are ids 0…N−1; shard i/n takes the ids ≡ i (mod n). They are
//! collected in chunks of `chunk_size`, each written to `<out>.parts/chunk-<j>.safetensors` as
//! soon as it is done; a restarted run keeps every chunk that reads back with the expected ids
//! and metadata. At the end the chunks merge into `<out>` and the parts folder goes. Each
//! trajectory depends only on (seed, id), and a chunk keeps id order, so the file has the same
//! bytes at any thread count, and merged shards equal the whole run.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use subdiff_dataset::{Dataset, DatasetMeta};
use subdiff_dynamics::KEYPOINT_PREFIX;

use crate::error::{Result, TaskError};
use crate::random_policy::{RandomPolicyConfig, collect_trajectory};
use crate::task::Task;

/// Which trajectories to collect, and how to store them.
#[derive(Debug, Clone, PartialEq)]
pub struct CollectPlan {
    /// N, trajectories in the whole run (paper: 10,000).
    pub episodes: usize,
    /// The run's seed.
    pub seed: u64,
    /// This shard, as (i, n): ids ≡ i (mod n). (0, 1) is the whole run.
    pub shard: (usize, usize),
    /// Trajectories per chunk file (the work lost to an interruption at most).
    pub chunk_size: usize,
}

/// Collects the plan's trajectories into `out`; `progress` is told how many trajectories are
/// done (including those found finished on disk) as each trajectory completes (the count may
/// arrive out of order from the worker threads: take the largest).
pub fn collect(
    task: &dyn Task,
    config: &RandomPolicyConfig,
    plan: &CollectPlan,
    out: &Path,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Dataset> {
    let (shard, shards) = plan.shard;
    if shards == 0 || shard >= shards || plan.chunk_size == 0 {
        return Err(plan_error(format!(
            "shard {shard}/{shards} and chunk size {} are invalid",
            plan.chunk_size
        )));
    }
    config.validate()?;
    let meta = DatasetMeta {
        task: task.name().to_string(),
        timestep: task.model().timestep(),
        substeps: task.model().control().substeps,
        seed: plan.seed,
        keypoint_names: (0..task.model().num_keypoints())
            .map(|i| format!("{KEYPOINT_PREFIX}{i}"))
            .collect(),
        model: Some(task.model().fingerprint()),
        policy: config.recorded(),
    };
    let ids: Vec<u64> = (0..plan.episodes as u64)
        .filter(|id| id % shards as u64 == shard as u64)
        .collect();
    let parts = parts_dir(out);
    std::fs::create_dir_all(&parts).map_err(|source| TaskError::Io {
        path: parts.clone(),
        source,
    })?;
    let mut chunks = Vec::new();
    let mut done = 0;
    for (j, chunk_ids) in ids.chunks(plan.chunk_size).enumerate() {
        let path = parts.join(format!("chunk-{j:05}.safetensors"));
        let chunk = match finished_chunk(&path, &meta, config.steps, chunk_ids) {
            Some(chunk) => {
                progress(done + chunk.len());
                chunk
            }
            None => {
                let finished = AtomicUsize::new(done);
                let trajectories = chunk_ids
                    .par_iter()
                    .map(|&id| {
                        let trajectory = collect_trajectory(task, config, plan.seed, id)?;
                        progress(finished.fetch_add(1, Ordering::Relaxed) + 1);
                        Ok(trajectory)
                    })
                    .collect::<Result<Vec<_>>>()?;
                let mut chunk = Dataset::new(meta.clone(), config.steps, task.max_obstacles())?;
                for trajectory in &trajectories {
                    chunk.push(trajectory)?;
                }
                chunk.write(&path)?;
                chunk
            }
        };
        done += chunk.len();
        chunks.push(chunk);
    }
    let dataset = if chunks.is_empty() {
        Dataset::new(meta, config.steps, task.max_obstacles())?
    } else {
        Dataset::merge(chunks)?
    };
    dataset.write(out)?;
    std::fs::remove_dir_all(&parts).map_err(|source| TaskError::Io {
        path: parts,
        source,
    })?;
    Ok(dataset)
}

/// Where the chunks of `out` are kept until the run completes.
pub fn parts_dir(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".parts");
    out.with_file_name(name)
}

/// A chunk already on disk, if it holds exactly `ids` of this run.
fn finished_chunk(path: &Path, meta: &DatasetMeta, steps: usize, ids: &[u64]) -> Option<Dataset> {
    let chunk = Dataset::read(path).ok()?;
    let same_ids =
        chunk.len() == ids.len() && ids.iter().enumerate().all(|(i, &id)| chunk.id(i) == id);
    (same_ids && chunk.meta() == meta && chunk.steps() == steps).then_some(chunk)
}

fn plan_error(problem: String) -> TaskError {
    TaskError::Script {
        name: "collect".into(),
        problem,
    }
}

/// For each goal (K × 3 values), the stacked distance in cm to the nearest state of the
/// dataset: how close the random policy came to the test goals.
pub fn coverage(dataset: &Dataset, goals: &[Vec<f64>]) -> Vec<f64> {
    goals
        .par_iter()
        .map(|goal| {
            let mut best = f64::INFINITY;
            for i in 0..dataset.len() {
                for t in 0..=dataset.steps() {
                    let d2: f64 = dataset
                        .state(i, t)
                        .iter()
                        .zip(goal)
                        .map(|(&a, b)| (f64::from(a) - b).powi(2))
                        .sum();
                    best = best.min(d2);
                }
            }
            100.0 * best.sqrt()
        })
        .collect()
}
