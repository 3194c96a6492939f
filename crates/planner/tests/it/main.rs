//! The planner crate's integration tests, one binary.

mod closed_loop;
mod generator;
mod mppi_planner;
mod receding;

use subdiff_planner::Reachability;

/// A reachability model made for the tests: d̂ = this many steps a metre of stacked distance.
struct Proportional(f64);

impl Reachability for Proportional {
    fn distances(&self, a: &[&[f32]], b: &[&[f32]]) -> subdiff_planner::Result<Vec<f64>> {
        Ok(a.iter()
            .zip(b)
            .map(|(a, b)| {
                let d2: f32 = a.iter().zip(*b).map(|(x, y)| (x - y) * (x - y)).sum();
                self.0 * f64::from(d2.sqrt())
            })
            .collect())
    }
}
