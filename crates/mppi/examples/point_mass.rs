// Steers a 2-D point mass from (0, 0) to (1, 0) around a disc obstacle of radius 0.2 at
// (0.5, 0). Run it with `cargo run -p subdiff-mppi --example point_mass`.
use subdiff_mppi::{Mppi, MppiConfig, Stepwise};

fn main() -> Result<(), subdiff_mppi::MppiError> {
    let dt = 0.1;
    // State [x, y, vx, vy]; control: acceleration, at most 1 m/s² per axis.
    let step = move |s: &[f64; 4], u: &[f64]| {
        [
            s[0] + dt * s[2],
            s[1] + dt * s[3],
            s[2] + dt * u[0],
            s[3] + dt * u[1],
        ]
    };
    let clearance = |s: &[f64; 4]| (s[0] - 0.5).hypot(s[1]) - 0.2;
    let mut problem = Stepwise {
        dynamics: step,
        running_cost: |s: &[f64; 4], _: &[f64]| {
            (s[0] - 1.0).powi(2) + s[1].powi(2) + 1e3 * (-clearance(s)).max(0.0)
        },
        terminal_cost: |s: &[f64; 4]| 10.0 * (s[2].powi(2) + s[3].powi(2)),
    };
    let config = MppiConfig {
        num_samples: 200,
        horizon: 20,
        noise_sigma: vec![0.5; 2],
        temperature: 0.05,
        u_min: vec![-1.0; 2],
        u_max: vec![1.0; 2],
        u_init: vec![0.0; 2],
        ..MppiConfig::default()
    };
    let mut mppi = Mppi::new(config)?;
    let (mut state, mut closest) = ([0.0; 4], f64::INFINITY);
    for _ in 0..60 {
        let command = mppi.command(&state, &mut problem)?;
        state = step(&state, &command.actions);
        closest = closest.min(clearance(&state));
    }
    let miss = (state[0] - 1.0).hypot(state[1]);
    println!(
        "after 6 s: {miss:.3} m from the goal; closest approach to the obstacle {closest:.3} m"
    );
    assert!(miss < 0.1 && closest > 0.0);
    Ok(())
}
