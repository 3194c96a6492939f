//! d̂ along a chain: the reachability estimate between consecutive states, in control steps,
//! for every chain of a batch in one call of the model (the paper's 4.2).

use subdiff_reachability::ReachabilityModel;

use crate::error::Result;

/// Estimates the control steps d̂(o_a, o_b) the MPC needs from o_a to o_b.
pub trait Reachability {
    /// d̂ for each pair (`a[i]`, `b[i]`), states of D values in metres.
    fn distances(&self, a: &[&[f32]], b: &[&[f32]]) -> Result<Vec<f64>>;
}

impl Reachability for ReachabilityModel {
    fn distances(&self, a: &[&[f32]], b: &[&[f32]]) -> Result<Vec<f64>> {
        let flat = |s: &[&[f32]]| s.concat();
        Ok(self
            .distance(&flat(a), &flat(b))?
            .into_iter()
            .map(f64::from)
            .collect())
    }
}

/// d̂ between consecutive states of each chain (`chains[c]` has M states: M − 1 segments),
/// all chains in one call.
pub fn segment_distances(
    reach: &dyn Reachability,
    chains: &[Vec<Vec<f32>>],
) -> Result<Vec<Vec<f64>>> {
    let pairs = chains.iter().flat_map(|chain| chain.windows(2));
    let (a, b): (Vec<&[f32]>, Vec<&[f32]>) = pairs.map(|w| (&w[0][..], &w[1][..])).unzip();
    let mut flat = reach.distances(&a, &b)?.into_iter();
    Ok(chains
        .iter()
        .map(|chain| flat.by_ref().take(chain.len() - 1).collect())
        .collect())
}

/// The largest of `segments` (0 for none).
pub fn largest(segments: &[f64]) -> f64 {
    segments.iter().copied().fold(0.0, f64::max)
}
