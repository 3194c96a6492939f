//! On a linear-quadratic system MPPI's closed loop comes within 10% of the LQR optimum.
//!
//! Double integrator, dt = 0.1: x = [position, velocity], u = acceleration;
//! cost Σₜ xₜᵀQxₜ + uₜᵀRuₜ with Q = diag(1, 0.1), R = 0.01, from x₀ = (1, 0).
//! The infinite-horizon optimum is x₀ᵀPx₀ (P from the discrete Riccati equation). MPPI plans
//! with K = 256 samples, H = 15, Σ = 0.25, λ = 0.02, and terminal cost xᵀ(P − Q)x, so that its receding-horizon
//! problem is the infinite-horizon one; the closed loop runs 80 steps and is charged
//! x₈₀ᵀPx₈₀ for the rest.

use nalgebra::{Matrix1, Matrix1x2, Matrix2, Vector2};
use subdiff_mppi::{Mppi, MppiConfig, Stepwise};

const DT: f64 = 0.1;

fn system() -> (Matrix2<f64>, Vector2<f64>, Matrix2<f64>, f64) {
    let a = Matrix2::new(1.0, DT, 0.0, 1.0);
    let b = Vector2::new(0.5 * DT * DT, DT);
    let q = Matrix2::new(1.0, 0.0, 0.0, 0.1);
    (a, b, q, 0.01)
}

/// P of the discrete algebraic Riccati equation, by fixed-point iteration.
fn riccati() -> Matrix2<f64> {
    let (a, b, q, r) = system();
    let mut p = q;
    for _ in 0..10_000 {
        let gain: Matrix1x2<f64> = (Matrix1::new(r) + b.transpose() * p * b)
            .try_inverse()
            .unwrap()
            * b.transpose()
            * p
            * a;
        let next = q + a.transpose() * p * a - a.transpose() * p * b * gain;
        if (next - p).norm() < 1e-14 {
            return next;
        }
        p = next;
    }
    panic!("Riccati iteration did not converge");
}

#[test]
fn mppi_comes_within_ten_percent_of_lqr() {
    let (a, b, q, r) = system();
    let p = riccati();
    let x0 = Vector2::new(1.0, 0.0);
    let optimum = (x0.transpose() * p * x0)[0];

    let config = MppiConfig {
        num_samples: 256,
        horizon: 15,
        noise_sigma: vec![0.25],
        temperature: 0.02,
        first_iterations: 10,
        iterations: 3,
        u_min: vec![-50.0],
        u_max: vec![50.0],
        u_init: vec![0.0],
        ..MppiConfig::default()
    };
    let mut mppi = Mppi::new(config).unwrap();
    let terminal = p - q;
    let mut problem = Stepwise {
        dynamics: |x: &Vector2<f64>, u: &[f64]| a * x + b * u[0],
        running_cost: |x: &Vector2<f64>, u: &[f64]| (x.transpose() * q * x)[0] + r * u[0] * u[0],
        terminal_cost: |x: &Vector2<f64>| (x.transpose() * terminal * x)[0],
    };
    let mut x = x0;
    let mut cost = 0.0;
    for _ in 0..80 {
        let u = mppi.command(&x, &mut problem).unwrap().actions[0];
        cost += (x.transpose() * q * x)[0] + r * u * u;
        x = a * x + b * u;
    }
    cost += (x.transpose() * p * x)[0];
    let ratio = cost / optimum;
    eprintln!("MPPI closed loop {cost:.5}, LQR optimum {optimum:.5}, ratio {ratio:.4}");
    assert!(
        (1.0 - 1e-9..=1.10).contains(&ratio),
        "MPPI {cost:.5} vs LQR {optimum:.5}: ratio {ratio:.4}"
    );
}
