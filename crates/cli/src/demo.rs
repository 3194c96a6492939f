//! `subdiff demo`: the main job of `cargo xtask demo`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use subdiff_dynamics::{ControlConfig, Model, RolloutPool, Rollouts, Simulator};

/// Options of `subdiff demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// The MJCF model (a gripper mocap body and keypoint sites k0, k1, ...).
    #[arg(long, default_value = "assets/models/chain.xml")]
    model: PathBuf,
    /// Rollouts in the batch (N).
    #[arg(long, default_value_t = 80)]
    samples: usize,
    /// Control steps per rollout (H).
    #[arg(long, default_value_t = 10)]
    horizon: usize,
    /// Worker threads; 0 = one per core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> Result<()> {
    let model = Model::from_xml_path(&args.model, ControlConfig::default())?;
    println!(
        "model {}: {} keypoints, timestep {} s, {} substeps, control period {} ms",
        model.source_name(),
        model.num_keypoints(),
        model.timestep(),
        model.control().substeps,
        model.control_period() * 1e3
    );

    // An episode: the gripper draws a horizontal circle of 5 cm radius in 100 control steps.
    let mut sim = Simulator::new(&model)?;
    let start = sim.observe();
    let steps = 100;
    let middle = model.num_keypoints() / 2;
    let (mut gripper_reach, mut middle_reach) = (0.0_f64, 0.0_f64);
    for t in 0..steps {
        let angle = std::f64::consts::TAU * t as f64 / steps as f64;
        let speed = std::f64::consts::TAU * 0.05 / steps as f64;
        sim.step([-speed * angle.sin(), speed * angle.cos(), 0.0])
            .with_context(|| format!("episode step {t}"))?;
        let now = sim.observe();
        gripper_reach = gripper_reach.max(distance(&start.gripper, &now.gripper));
        middle_reach = middle_reach.max(distance(&start.keypoints[middle], &now.keypoints[middle]));
    }
    let end = sim.observe();
    println!(
        "episode: {steps} control steps ({:.2} s simulated); the gripper strayed up to {:.1} cm \
         from its start, keypoint k{middle} up to {:.1} cm",
        sim.time(),
        gripper_reach * 100.0,
        middle_reach * 100.0,
    );

    // A batch: N rollouts from the episode's end, each pushing the gripper 1 cm per step along
    // its own horizontal direction.
    let pool = RolloutPool::new(&model, args.threads)?;
    let (n, h) = (args.samples, args.horizon);
    let controls: Vec<f64> = (0..n)
        .flat_map(|i| {
            let angle = std::f64::consts::TAU * i as f64 / n as f64;
            (0..h).flat_map(move |_| [0.01 * angle.cos(), 0.01 * angle.sin(), 0.0])
        })
        .collect();
    let mut out = Rollouts::new(n, h, model.num_keypoints());
    let began = Instant::now();
    pool.rollout(&sim.state(), &controls, &mut out)?;
    let seconds = began.elapsed().as_secs_f64();
    let physics_steps = n * h * model.control().substeps;
    let tip = model.num_keypoints() - 1;
    let spread = (0..n)
        .map(|i| {
            let last = out.keypoints_at(i, h - 1);
            distance(
                &end.keypoints[tip],
                &[last[3 * tip], last[3 * tip + 1], last[3 * tip + 2]],
            )
        })
        .fold(0.0_f64, f64::max);
    let diverged = out.divergence().iter().filter(|d| d.is_some()).count();
    println!(
        "rollouts: {n} x {h} control steps on {} threads = {physics_steps} physics steps in {:.1} ms ({:.0} steps/s)",
        pool.num_threads(),
        seconds * 1e3,
        physics_steps as f64 / seconds
    );
    println!(
        "          tip keypoint k{tip} moved up to {:.1} cm; {diverged} rollouts diverged",
        spread * 100.0
    );
    Ok(())
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}
