//! Fitting a configuration to observed keypoints: what a state estimator (motion capture, a
//! rope tracker) gives, turned into the full physics state that rollouts start from.
//!
//! Damped Gauss–Newton (Levenberg–Marquardt) over the joint positions, with MuJoCo's analytic
//! site Jacobians: each iteration solves (JᵀJ + μ·I) δ = Jᵀr for the keypoint residual r and
//! integrates δ on the configuration manifold (`mj_integratePos`: quaternions stay unit). The
//! step is kept only if it lowers the residual; μ shrinks after a kept step and grows after a
//! refused one. Directions the keypoints do not see (a link's twist about its own axis) stay
//! where the starting configuration had them.

use crate::error::{DynamicsError, Result};
use crate::simulator::Simulator;

/// How far a fit went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// The root mean square distance between fitted and target keypoints, metres.
    pub rms: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// The most iterations of one fit.
const MAX_ITERATIONS: usize = 200;
/// The residual below which a fit stops: 1 µm RMS.
const TOLERANCE: f64 = 1e-6;

impl Simulator {
    /// Moves to the configuration whose keypoints best match `keypoints` (K × 3 values,
    /// metres), starting from the current one, with the gripper at `gripper` and every
    /// velocity zero. Converges to the nearest fit: start from a configuration near the
    /// observed one (the previous fit, when tracking). The state's other parts (time,
    /// obstacles) are kept.
    pub fn fit_keypoints(&mut self, keypoints: &[f64], gripper: [f64; 3]) -> Result<Fit> {
        let k = self.model().num_keypoints();
        if keypoints.len() != k * 3 {
            return Err(DynamicsError::Shape {
                name: "keypoints",
                expected: k * 3,
                got: keypoints.len(),
            });
        }
        if !keypoints.iter().chain(&gripper).all(|x| x.is_finite()) {
            return Err(DynamicsError::Restore(
                "keypoints and gripper must be finite".into(),
            ));
        }
        self.place_gripper(gripper)?;
        let nv = self.model().raw().nv() as usize;
        let data = self.raw_mut();
        data.qvel_mut().fill(0.0);
        data.qacc_warmstart_mut().fill(0.0);
        let mut residual = self.residual(keypoints);
        let mut cost = squared_norm(&residual);
        let mut damping = 1e-3;
        let mut iterations = 0;
        while iterations < MAX_ITERATIONS && cost / k as f64 > TOLERANCE * TOLERANCE {
            iterations += 1;
            let jacobian = self.keypoint_jacobian(nv);
            let (normal, gradient) = normal_equations(&jacobian, &residual, nv);
            let before = self.raw().qpos().to_vec();
            let mut accepted = false;
            while damping < 1e10 {
                let mut damped = normal.clone();
                for i in 0..nv {
                    damped[i * nv + i] += damping * (1.0 + normal[i * nv + i]);
                }
                let Some(step) = cholesky_solve(&mut damped, &gradient, nv) else {
                    damping *= 10.0;
                    continue;
                };
                let mut qpos = before.clone();
                self.model().raw().integrate_pos(&mut qpos, &step, 1.0);
                self.raw_mut().qpos_mut().copy_from_slice(&qpos);
                let trial = self.residual(keypoints);
                let trial_cost = squared_norm(&trial);
                if trial_cost < cost {
                    (residual, cost, accepted) = (trial, trial_cost, true);
                    damping = (damping / 3.0).max(1e-9);
                    break;
                }
                damping *= 4.0;
            }
            if !accepted {
                self.raw_mut().qpos_mut().copy_from_slice(&before);
                self.raw_mut().kinematics();
                break;
            }
        }
        Ok(Fit {
            rms: (cost / k as f64).sqrt(),
            iterations,
        })
    }

    /// target − keypoints, after refreshing the kinematics of the current qpos.
    fn residual(&mut self, target: &[f64]) -> Vec<f64> {
        self.raw_mut().kinematics();
        let now = self.observe().stacked_keypoints();
        target.iter().zip(&now).map(|(t, n)| t - n).collect()
    }

    /// d(keypoints)/d(qvel), `[3K, nv]` row-major.
    fn keypoint_jacobian(&mut self, nv: usize) -> Vec<f64> {
        self.raw_mut().com_pos();
        let sites = self.model().keypoint_sites().to_vec();
        let mut jacobian = Vec::with_capacity(sites.len() * 3 * nv);
        for site in sites {
            let (jacp, _) = self.raw().jac_site(true, false, site);
            jacobian.extend_from_slice(&jacp);
        }
        jacobian
    }
}

fn squared_norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// JᵀJ (`[nv, nv]`) and Jᵀr.
fn normal_equations(jacobian: &[f64], residual: &[f64], nv: usize) -> (Vec<f64>, Vec<f64>) {
    let mut normal = vec![0.0; nv * nv];
    let mut gradient = vec![0.0; nv];
    for (row, r) in jacobian.chunks_exact(nv).zip(residual) {
        for i in 0..nv {
            gradient[i] += row[i] * r;
            for j in 0..nv {
                normal[i * nv + j] += row[i] * row[j];
            }
        }
    }
    (normal, gradient)
}

/// Solves A x = b for a symmetric positive definite A (`[n, n]`, overwritten by its Cholesky
/// factor); `None` if A is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    for j in 0..n {
        let diagonal = a[j * n + j] - (0..j).map(|k| a[j * n + k].powi(2)).sum::<f64>();
        // NaN fails too.
        if diagonal.is_nan() || diagonal <= 0.0 {
            return None;
        }
        let pivot = diagonal.sqrt();
        a[j * n + j] = pivot;
        for i in j + 1..n {
            let dot: f64 = (0..j).map(|k| a[i * n + k] * a[j * n + k]).sum();
            a[i * n + j] = (a[i * n + j] - dot) / pivot;
        }
    }
    let mut y = b.to_vec();
    for i in 0..n {
        y[i] = (y[i] - (0..i).map(|k| a[i * n + k] * y[k]).sum::<f64>()) / a[i * n + i];
    }
    for i in (0..n).rev() {
        y[i] = (y[i] - (i + 1..n).map(|k| a[k * n + i] * y[k]).sum::<f64>()) / a[i * n + i];
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::cholesky_solve;

    #[test]
    fn cholesky_solves_a_positive_definite_system_and_refuses_an_indefinite_one() {
        let mut a = vec![4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum())
            .collect();
        let solved = cholesky_solve(&mut a, &b, 3).unwrap();
        for (s, e) in solved.iter().zip(x) {
            assert!((s - e).abs() < 1e-12, "{solved:?}");
        }
        let mut indefinite = vec![1.0, 2.0, 2.0, 1.0];
        assert!(cholesky_solve(&mut indefinite, &[1.0, 1.0], 2).is_none());
    }
}
