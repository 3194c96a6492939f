//! Shared inputs of the simulator benchmarks, so that each measures the same work as its peer
//! (`peer/rollout.py` builds the same controls on the same models).

use std::path::PathBuf;

use subdiff_dynamics::{ControlConfig, Model};

/// The path of `assets/<relative>`, for example `asset("models/chain.xml")`.
pub fn asset(relative: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets")).join(relative)
}

/// A model the rollout benchmarks run, with the control it runs under.
#[derive(Debug, Clone, Copy)]
pub struct BenchModel {
    /// The name, also the criterion group's prefix (`<name>_rollout`).
    pub name: &'static str,
    /// The MJCF file under `assets/`.
    pub file: &'static str,
    /// Physics steps per control step.
    pub substeps: usize,
}

impl BenchModel {
    /// Loads the model with its control (|u| ≤ 2 cm, the tasks' bound).
    pub fn load(&self) -> Model {
        let control = ControlConfig {
            substeps: self.substeps,
            max_delta: 0.02,
        };
        Model::from_xml_path(asset(self.file), control).expect("the benchmark model loads")
    }
}

/// The 10-link chain at 2 ms × 10 (no contacts), and the tasks' own models at their own
/// 4 ms × 5 with their contacts (the rope on its table, the notebook on the floor).
/// `peer/rollout.py` keeps the same list.
pub const MODELS: [BenchModel; 3] = [
    BenchModel {
        name: "chain",
        file: "models/chain.xml",
        substeps: 10,
    },
    BenchModel {
        name: "rope",
        file: "models/rope.xml",
        substeps: 5,
    },
    BenchModel {
        name: "notebook",
        file: "models/notebook.xml",
        substeps: 5,
    },
];

/// Control sequences `[N,H,3]`: rollout i moves the gripper 1 cm per step along the horizontal
/// direction at angle 2πi/N, rising 2 mm per step.
pub fn fan_controls(samples: usize, horizon: usize) -> Vec<f64> {
    (0..samples)
        .flat_map(|i| {
            let angle = std::f64::consts::TAU * i as f64 / samples as f64;
            (0..horizon).flat_map(move |_| [0.01 * angle.cos(), 0.01 * angle.sin(), 0.002])
        })
        .collect()
}
