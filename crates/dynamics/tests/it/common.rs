//! Shared fixtures.

use subdiff_dynamics::{ControlConfig, Model, Simulator};

/// The 10-link chain of `assets/models/chain.xml`.
pub fn chain() -> Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
    Model::from_xml_path(path, ControlConfig::default()).expect("the chain model loads")
}

/// A varied control for step `t`: a slow horizontal circle with a vertical wobble, metres.
pub fn wiggle(t: usize) -> [f64; 3] {
    let a = 0.37 * t as f64;
    [0.012 * a.cos(), 0.012 * a.sin(), 0.004 * (1.9 * a).sin()]
}

/// A chain simulation after `steps` controls of [`wiggle`], so that it is in motion.
pub fn moving_chain(steps: usize) -> Simulator {
    let mut sim = Simulator::new(&chain()).unwrap();
    for t in 0..steps {
        sim.step(wiggle(t)).unwrap();
    }
    sim
}

/// `[N,H,3]` controls: rollout i follows [`wiggle`] shifted by i steps and scaled.
pub fn batch_controls(samples: usize, horizon: usize) -> Vec<f64> {
    (0..samples)
        .flat_map(|i| {
            (0..horizon).flat_map(move |t| wiggle(t + 3 * i).map(|x| x * (0.5 + 0.1 * i as f64)))
        })
        .collect()
}
