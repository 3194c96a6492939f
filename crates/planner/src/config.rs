//! `PlannerConfig`: every setting of the planners and every switch the ablations need, one
//! TOML file (`deny_unknown_fields`; a missing field takes its default, the paper's value
//! where the paper states one). A config is checked where it comes in: read from files
//! (`layers`: the error names the file), or built in code and given to [`Method::planner`],
//! which checks it once for every part it builds.
//!
//! [`Method::planner`]: crate::Method::planner

use serde::{Deserialize, Serialize};
use subdiff_mppi::{GoalSetConfig, MppiConfig, ReachRule};

use crate::error::{Error, Result};
use crate::generator::GeneratorConfig;

/// The planners' settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// MPPI (the paper's K = 80, H = 10, …). Its horizon H is also the reachability threshold
    /// of the level loop: d̂ < H means reachable.
    pub mppi: MppiConfig,
    /// The goal-set cost (the paper's λ_remote, γ, λ_col, λ_smooth).
    pub goal_set: GoalSetConfig,
    /// When the tracker counts a subgoal as reached: within 6 cm, or beaten by a later
    /// subgoal (`skip_beaten`). This implementation's choice (the paper states no rule), made
    /// on the rope validation set against the 3 cm threshold alone: 14.51 ± 8.10 against
    /// 14.57 ± 8.35 cm (docs/results.md), no real difference with regeneration every 10 steps.
    pub reach: ReachRule,
    /// The level loop: redistribution, resolution, chains per level, the sampler.
    pub generator: GeneratorConfig,
    /// Control steps between regenerations of the chain (paper: 10).
    pub regenerate_every: usize,
    /// Progress towards the goal between regenerations (stacked distance, metres) below which
    /// the level loop is made to go one level finer than before, for the rest of the episode;
    /// 0 = never (the paper's adaptive resolution alone). See [`GeneratorSource`].
    ///
    /// [`GeneratorSource`]: crate::GeneratorSource
    pub stall_progress: f64,
    /// The oracle's most subgoals a chain (the finest level's 16 after o_cur).
    pub oracle_subgoals: usize,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            mppi: MppiConfig::default(),
            goal_set: GoalSetConfig::default(),
            reach: ReachRule {
                threshold: 0.06,
                skip_beaten: true,
            },
            generator: GeneratorConfig::default(),
            regenerate_every: 10,
            stall_progress: 0.0,
            oracle_subgoals: 16,
        }
    }
}

impl PlannerConfig {
    /// H, the horizon in control steps, as the reachability threshold.
    pub fn horizon(&self) -> f64 {
        self.mppi.horizon as f64
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        self.mppi.validate()?;
        self.reach.validate()?;
        self.generator.validate()?;
        if !(self.stall_progress.is_finite() && self.stall_progress >= 0.0) {
            return Err(Error::Config(format!(
                "stall_progress must be a distance of 0 or more, got {}",
                self.stall_progress
            )));
        }
        if self.regenerate_every == 0 || self.oracle_subgoals == 0 {
            return Err(Error::Config(
                "regenerate_every and oracle_subgoals must be at least 1".into(),
            ));
        }
        Ok(())
    }
}
