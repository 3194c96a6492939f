//! The MPPI update: cost falls with iterations, bounds hold, weights, warm start, determinism.

use subdiff_mppi::{BatchCost, ControlBatch, Mppi, MppiConfig, MppiError, Stepwise};

/// A 2-D single integrator steered to (1, −0.5): x' = x + u.
fn integrator() -> impl BatchCost<[f64; 2]> {
    Stepwise {
        dynamics: |x: &[f64; 2], u: &[f64]| [x[0] + u[0], x[1] + u[1]],
        running_cost: |x: &[f64; 2], u: &[f64]| {
            (x[0] - 1.0).powi(2) + (x[1] + 0.5).powi(2) + 0.1 * (u[0] * u[0] + u[1] * u[1])
        },
        terminal_cost: |_: &[f64; 2]| 0.0,
    }
}

fn config() -> MppiConfig {
    MppiConfig {
        num_samples: 64,
        horizon: 8,
        noise_sigma: vec![0.01, 0.01],
        temperature: 0.05,
        u_min: vec![-0.3, -0.3],
        u_max: vec![0.3, 0.3],
        u_init: vec![0.0, 0.0],
        ..MppiConfig::default()
    }
}

fn plan_cost(plan: &[f64]) -> f64 {
    let mut costs = [0.0];
    let batch = ControlBatch::new(plan, 1, plan.len() / 2, 2).unwrap();
    integrator()
        .evaluate(&[0.0, 0.0], &batch, &mut costs)
        .unwrap();
    costs[0]
}

#[test]
fn the_plan_cost_falls_with_iterations() {
    let mut costs = vec![plan_cost(&[0.0; 16])];
    for iterations in [1, 3, 10, 30] {
        let cfg = MppiConfig {
            first_iterations: iterations,
            u_per_command: 8,
            ..config()
        };
        let plan = Mppi::new(cfg)
            .unwrap()
            .command(&[0.0, 0.0], &mut integrator())
            .unwrap()
            .actions;
        costs.push(plan_cost(&plan));
    }
    assert!(
        costs.windows(2).all(|w| w[1] < w[0]),
        "plan costs {costs:?}"
    );
}

#[test]
fn samples_and_commands_respect_the_bounds() {
    // The cost rewards ever larger controls: every sample presses on the bounds.
    let mut greedy = |_: &(), controls: &ControlBatch<'_>, costs: &mut [f64]| {
        for (k, cost) in costs.iter_mut().enumerate() {
            *cost = -controls.sample(k).iter().step_by(2).sum::<f64>()
                + controls.sample(k).iter().skip(1).step_by(2).sum::<f64>();
        }
    };
    let cfg = MppiConfig {
        noise_sigma: vec![1.0, 1.0],
        u_min: vec![-0.1, -0.2],
        u_max: vec![0.3, 0.05],
        ..config()
    };
    let mut mppi = Mppi::new(cfg).unwrap();
    for _ in 0..5 {
        let command = mppi.command(&(), &mut greedy).unwrap();
        let samples = mppi.samples();
        for pair in samples.as_slice().chunks_exact(2) {
            assert!(
                (-0.1..=0.3).contains(&pair[0]) && (-0.2..=0.05).contains(&pair[1]),
                "{pair:?}"
            );
        }
        assert!(
            command.actions[0] <= 0.3 && command.actions[0] > 0.2,
            "{:?}",
            command.actions
        );
        assert!(
            command.actions[1] >= -0.2 && command.actions[1] < -0.1,
            "{:?}",
            command.actions
        );
    }
}

#[test]
fn weights_sum_to_one_and_infeasible_samples_get_none() {
    let mut half_infeasible = |_: &(), controls: &ControlBatch<'_>, costs: &mut [f64]| {
        for (k, cost) in costs.iter_mut().enumerate() {
            *cost = if k % 2 == 0 {
                f64::NAN
            } else {
                controls.sample(k).iter().map(|u| u * u).sum()
            };
        }
    };
    let mut mppi = Mppi::new(config()).unwrap();
    let command = mppi.command(&(), &mut half_infeasible).unwrap();
    let total: f64 = mppi.weights().iter().sum();
    assert!((total - 1.0).abs() < 1e-12, "weights sum to {total}");
    assert!(mppi.weights().iter().step_by(2).all(|&w| w == 0.0));
    let d = command.diagnostics;
    assert_eq!(d.infeasible_samples, 32);
    assert!((1.0..=32.0).contains(&d.effective_sample_size), "{d:?}");
    assert!(d.min_cost <= d.mean_cost && d.mean_cost.is_finite());

    let mut hopeless = |_: &(), _: &ControlBatch<'_>, costs: &mut [f64]| costs.fill(f64::INFINITY);
    assert!(matches!(
        mppi.command(&(), &mut hopeless),
        Err(MppiError::AllSamplesInfeasible { samples: 64 })
    ));
}

#[test]
fn the_warm_start_shifts_the_plan_and_appends_u_init() {
    // Negligible noise: the update leaves the plan as set.
    let cfg = MppiConfig {
        horizon: 5,
        u_per_command: 2,
        noise_sigma: vec![1e-30, 1e-30],
        u_init: vec![0.05, -0.05],
        u_min: vec![-1.0; 2],
        u_max: vec![1.0; 2],
        ..config()
    };
    let mut mppi = Mppi::new(cfg).unwrap();
    assert_eq!(mppi.nominal(), [0.05, -0.05].repeat(5));
    let plan: Vec<f64> = (1..=10).map(|i| i as f64 / 10.0).collect();
    mppi.set_nominal(&plan).unwrap();
    let mut flat = |_: &(), _: &ControlBatch<'_>, costs: &mut [f64]| costs.fill(1.0);
    let command = mppi.command(&(), &mut flat).unwrap();
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    assert!(close(&command.actions, &plan[..4]), "{:?}", command.actions);
    let expected = [&plan[4..], &[0.05, -0.05, 0.05, -0.05]].concat();
    assert!(close(mppi.nominal(), &expected), "{:?}", mppi.nominal());
    assert_eq!(command.diagnostics.iterations, 5);
    assert_eq!(
        mppi.command(&(), &mut flat).unwrap().diagnostics.iterations,
        2
    );
    mppi.reset();
    assert_eq!(
        mppi.command(&(), &mut flat).unwrap().diagnostics.iterations,
        5
    );
}

#[test]
fn the_same_seed_gives_the_same_bits_at_any_thread_count() {
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut mppi = Mppi::new(MppiConfig { seed, ..config() }).unwrap();
            let mut problem = integrator();
            let mut x = [0.0, 0.0];
            let mut trace = Vec::new();
            for _ in 0..6 {
                let u = mppi.command(&x, &mut problem).unwrap().actions;
                x = [x[0] + u[0], x[1] + u[1]];
                trace.extend(u.iter().map(|v| v.to_bits()));
            }
            trace.extend(mppi.nominal().iter().map(|v| v.to_bits()));
            trace
        })
    };
    assert_eq!(run(1, 7), run(2, 7));
    assert_ne!(run(2, 7), run(2, 8));
    // A reset restarts the streams: the same episode again.
    let mut mppi = Mppi::new(config()).unwrap();
    let first = mppi.command(&[0.0, 0.0], &mut integrator()).unwrap();
    mppi.command(&[0.1, 0.0], &mut integrator()).unwrap();
    mppi.reset();
    assert_eq!(mppi.command(&[0.0, 0.0], &mut integrator()).unwrap(), first);
}

#[test]
fn evaluation_errors_and_bad_nominals_are_reported() {
    struct Failing;
    impl BatchCost<()> for Failing {
        fn evaluate(
            &mut self,
            _: &(),
            _: &ControlBatch<'_>,
            _: &mut [f64],
        ) -> Result<(), subdiff_mppi::EvalError> {
            Err("the simulator is gone".into())
        }
    }
    let mut mppi = Mppi::new(config()).unwrap();
    let err = mppi.command(&(), &mut Failing).unwrap_err();
    assert_eq!(
        err.to_string(),
        "evaluating the sampled controls failed: the simulator is gone"
    );
    assert!(matches!(
        mppi.set_nominal(&[0.0; 3]),
        Err(MppiError::Shape {
            expected: 16,
            got: 3,
            ..
        })
    ));
}

#[test]
fn the_control_cost_adds_lambda_u_sigma_inverse_epsilon_to_each_sample() {
    let plan: Vec<f64> = (0..16).map(|j| 0.01 * (j as f64 - 7.0)).collect();
    let run = |control_cost: bool| {
        let cfg = MppiConfig {
            first_iterations: 1,
            control_cost,
            ..config()
        };
        let mut mppi = Mppi::new(cfg).unwrap();
        mppi.set_nominal(&plan).unwrap();
        mppi.command(&[0.0, 0.0], &mut integrator()).unwrap();
        (mppi.costs().to_vec(), mppi.samples().as_slice().to_vec())
    };
    let ((plain, samples), (with, same_samples)) = (run(false), run(true));
    assert_eq!(samples, same_samples);
    let c = config();
    for k in 0..c.num_samples {
        let sample = &samples[k * 16..(k + 1) * 16];
        let term: f64 = (0..16)
            .map(|j| plan[j] * (sample[j] - plan[j]) / c.noise_sigma[j % 2])
            .sum();
        let expected = plain[k] + c.temperature * term;
        assert!(
            (with[k] - expected).abs() < 1e-9,
            "{k}: {} vs {expected}",
            with[k]
        );
    }
    assert!(plain.iter().zip(&with).any(|(a, b)| a != b));
}
