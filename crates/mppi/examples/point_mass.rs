//! Steers a 2-D point mass from (0, 0) to (1, 0) around a disc obstacle at (0.5, 0).
//!
//! `cargo run -p subdiff-mppi --example point_mass`

use subdiff_mppi::{Mppi, MppiConfig, Stepwise};

const DT: f64 = 0.1;
const OBSTACLE: ([f64; 2], f64) = ([0.5, 0.0], 0.2);

fn main() -> Result<(), subdiff_mppi::MppiError> {
    let bound = vec![1.0, 1.0];
    let config = MppiConfig {
        num_samples: 200,
        horizon: 20,
        noise_sigma: vec![0.5; 2],
        temperature: 0.05,
        u_min: bound.iter().map(|b| -b).collect(),
        u_max: bound,
        u_init: vec![0.0; 2],
        ..MppiConfig::default()
    };
    let mut mppi = Mppi::new(config)?;
    // State [x, y, vx, vy]; control: acceleration.
    let step = |s: &[f64; 4], u: &[f64]| {
        [
            s[0] + DT * s[2],
            s[1] + DT * s[3],
            s[2] + DT * u[0],
            s[3] + DT * u[1],
        ]
    };
    let clearance = |s: &[f64; 4]| (s[0] - OBSTACLE.0[0]).hypot(s[1] - OBSTACLE.0[1]) - OBSTACLE.1;
    let mut problem = Stepwise {
        dynamics: step,
        running_cost: |s: &[f64; 4], _: &[f64]| {
            (s[0] - 1.0).powi(2) + s[1].powi(2) + 1e3 * (-clearance(s)).max(0.0)
        },
        terminal_cost: |s: &[f64; 4]| 10.0 * (s[2].powi(2) + s[3].powi(2)),
    };
    let mut state = [0.0, 0.0, 0.0, 0.0];
    let mut closest = f64::INFINITY;
    for t in 0..60 {
        let command = mppi.command(&state, &mut problem)?;
        state = step(&state, &command.actions);
        closest = closest.min(clearance(&state));
        if t % 10 == 9 {
            println!(
                "t = {:.1} s: at ({:+.3}, {:+.3}), cost {:.3}",
                (t + 1) as f64 * DT,
                state[0],
                state[1],
                command.diagnostics.min_cost
            );
        }
    }
    println!(
        "closest approach to the obstacle: {closest:.3} m; final distance to the goal: {:.3} m",
        (state[0] - 1.0).hypot(state[1])
    );
    Ok(())
}
