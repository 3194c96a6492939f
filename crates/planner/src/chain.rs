//! The chain a subgoal source makes, as every maker of one holds it (f32 states, o_cur first,
//! the goal last: [`Generated`]), and its one conversion into what the tracker follows and the
//! episode records ([`Generation`]: o_cur left out, f64 values, the goal exact).

use subdiff_tasks::Generation;

use crate::reach::largest;

/// A generated chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// The chain, o_cur first and o_G last (the goal alone after o_cur at level 0).
    pub chain: Vec<Vec<f32>>,
    /// The level it comes from (0: o_G was within reach).
    pub level: usize,
    /// d̂ between its consecutive states, control steps (none where no d̂ was measured).
    pub segments: Vec<f64>,
}

impl Generated {
    /// The largest d̂ between consecutive states (0 with no segments).
    pub fn largest_distance(&self) -> f64 {
        largest(&self.segments)
    }

    /// The chain towards `goal` as the tracker follows it and the episode records it, made in
    /// `seconds`: o_cur left out, the values widened to f64, and the last state `goal` itself
    /// rather than its round trip through f32.
    pub fn generation(&self, goal: &[f64], seconds: f64) -> Generation {
        let mut chain: Vec<Vec<f64>> = self.chain[1..]
            .iter()
            .map(|state| state.iter().map(|&v| f64::from(v)).collect())
            .collect();
        if let Some(last) = chain.last_mut() {
            *last = goal.to_vec();
        }
        Generation {
            chain,
            level: self.level,
            max_distance: self.largest_distance(),
            seconds,
        }
    }
}

/// `state` narrowed to f32, as the networks take it.
pub fn to_f32(state: &[f64]) -> Vec<f32> {
    state.iter().map(|&v| v as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_generation_leaves_out_o_cur_and_ends_at_the_goal_exactly() {
        let goal = [0.1f64, 0.2, 0.3];
        let generated = Generated {
            chain: vec![vec![0.0; 3], vec![0.05, 0.1, 0.15], to_f32(&goal)],
            level: 1,
            segments: vec![4.0, 7.5],
        };
        let generation = generated.generation(&goal, 0.25);
        assert_eq!(generation.chain.len(), 2);
        assert_eq!(
            generation.chain[0],
            vec![0.05f32 as f64, 0.1f32 as f64, 0.15f32 as f64]
        );
        // 0.1 as f32 widened is not 0.1: the goal is the episode's own.
        assert_ne!(f64::from(0.1f32), 0.1);
        assert_eq!(generation.chain[1], goal.to_vec());
        assert_eq!(
            (
                generation.level,
                generation.max_distance,
                generation.seconds
            ),
            (1, 7.5, 0.25)
        );
    }
}
