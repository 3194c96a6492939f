//! Rolls out a fan of gripper motions on the 10-link chain and prints where its tip ends up.
//!
//! `cargo run -p subdiff-dynamics --example chain_rollout` (after `cargo xtask setup`).

use subdiff_dynamics::{ControlConfig, Model, RolloutPool, Rollouts, Simulator};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models/chain.xml");
    let model = Model::from_xml_path(path, ControlConfig::default())?;
    let start = Simulator::new(&model)?.state();
    let (samples, horizon) = (8, 25);
    // Rollout i moves the gripper 1 cm per control step along the direction at angle 2πi/8.
    let controls: Vec<f64> = (0..samples)
        .flat_map(|i| {
            let angle = std::f64::consts::TAU * i as f64 / samples as f64;
            (0..horizon).flat_map(move |_| [0.01 * angle.cos(), 0.01 * angle.sin(), 0.0])
        })
        .collect();
    let pool = RolloutPool::new(&model, 0)?;
    let mut out = Rollouts::new(samples, horizon, model.num_keypoints());
    pool.rollout(&start, &controls, &mut out)?;
    for i in 0..samples {
        let tip = &out.keypoints_at(i, horizon - 1)[27..30];
        println!(
            "rollout {i}: tip keypoint k9 at ({:+.3}, {:+.3}, {:+.3}) m",
            tip[0], tip[1], tip[2]
        );
    }
    Ok(())
}
