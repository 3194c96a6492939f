//! `Method`: the planners by name, and the one factory that builds them from a
//! [`PlannerConfig`] and the trained [`Models`].

use std::fmt;
use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;

use candle_core::Device;
use subdiff_baselines::{DecisionDiffuser, DiffusionPolicy, Learned};
use subdiff_diffusion::{DiffuserConfig, SubgoalDiffuser};
use subdiff_dynamics::Model;
use subdiff_reachability::ReachabilityModel;
use subdiff_tasks::Planner;

use crate::config::PlannerConfig;
use crate::decision_planner::DecisionPlanner;
use crate::error::{Error, Result};
use crate::generator::SubgoalGenerator;
use crate::level_sampler::{DiffuserSampler, LevelSampler, StraightLine};
use crate::mppi_planner::MppiPlanner;
use crate::policy_planner::PolicyPlanner;
use crate::receding::RecedingHorizon;
use crate::source::{GeneratorSource, Oracle, SubgoalSource};
use crate::subgoal_planner::SubgoalPlanner;
use crate::tracker::ChainTracker;

/// A planning method of the evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// MPPI alone towards the goal (the paper's baseline).
    Mppi,
    /// The Subgoal Diffuser: the level loop over the trained diffuser, tracked by MPPI.
    SubgoalDiffuser,
    /// The same loop and tracker with straight-line chains (a control row).
    StraightLine,
    /// The same tracker with the pair's own goal-script states (a control row).
    Oracle,
    /// The goal-conditioned Diffusion Policy (a baseline of the paper): its actions straight
    /// to the simulator.
    DiffusionPolicy,
    /// The Decision Diffuser (a baseline of the paper): a dense plan of states and inverse
    /// dynamics, its actions straight to the simulator.
    DecisionDiffuser,
}

impl Method {
    /// Every method, in report order.
    pub const ALL: [Method; 6] = [
        Method::SubgoalDiffuser,
        Method::DiffusionPolicy,
        Method::DecisionDiffuser,
        Method::Mppi,
        Method::StraightLine,
        Method::Oracle,
    ];

    /// Its name in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Mppi => "mppi",
            Method::SubgoalDiffuser => "subgoal-diffuser",
            Method::StraightLine => "straight-line",
            Method::Oracle => "oracle",
            Method::DiffusionPolicy => "diffusion-policy",
            Method::DecisionDiffuser => "decision-diffuser",
        }
    }

    /// The version of its behaviour: bump it when a change to the code makes its episodes
    /// come out otherwise with the same config and models. Kept episodes hold it in their key,
    /// and `crates/cli/tests/behaviour.rs` fails on a changed episode whose version is not new.
    pub fn behaviour(self) -> u32 {
        match self {
            Method::Mppi
            | Method::SubgoalDiffuser
            | Method::StraightLine
            | Method::Oracle
            | Method::DiffusionPolicy
            | Method::DecisionDiffuser => 1,
        }
    }

    /// The checkpoint folders it loads from a models folder.
    pub fn folders(self) -> &'static [&'static str] {
        match self {
            Method::SubgoalDiffuser => &["diffuser", "reachability"],
            Method::StraightLine => &["reachability"],
            Method::DiffusionPolicy => &["diffusion-policy"],
            Method::DecisionDiffuser => &["decision-diffuser"],
            Method::Mppi | Method::Oracle => &[],
        }
    }

    /// The planner for `model`, on `threads` rollout workers (0: one per core); `config` is
    /// checked here, once, for every part built from it.
    pub fn planner(
        self,
        model: &Model,
        config: &PlannerConfig,
        models: &Models,
        threads: usize,
    ) -> Result<Box<dyn Planner>> {
        config.validate()?;
        let state_dim = model.num_keypoints() * 3;
        match self {
            Method::DiffusionPolicy => {
                let policy = models.baseline(&models.policy, "Diffusion Policy", state_dim)?;
                return Ok(Box::new(PolicyPlanner::new(policy)));
            }
            Method::DecisionDiffuser => {
                let decision = models.baseline(&models.decision, "Decision Diffuser", state_dim)?;
                return Ok(Box::new(DecisionPlanner::new(decision)));
            }
            _ => {}
        }
        if self == Method::Mppi {
            let planner =
                MppiPlanner::new(model, config.mppi.clone(), config.goal_set.clone(), threads)?;
            return Ok(Box::new(planner));
        }
        let tracker = ChainTracker::new(
            model,
            config.mppi.clone(),
            config.goal_set.clone(),
            config.reach.clone(),
            threads,
        )?;
        let source: Box<dyn SubgoalSource> = match self {
            Method::Oracle => Box::new(Oracle::new(config.oracle_subgoals)),
            Method::SubgoalDiffuser if config.generator.receding_horizon => {
                let reach = models.reachability(state_dim)?;
                Box::new(RecedingHorizon::new(
                    models.diffuser(state_dim)?,
                    reach,
                    config.generator.sampler(),
                    config.generator.resolution,
                    config.generator.stop_threshold(config.horizon()),
                )?)
            }
            _ => {
                let reach = models.reachability(state_dim)?;
                let diffuser = models.diffuser(state_dim);
                let sampler: Box<dyn LevelSampler> = match self {
                    Method::SubgoalDiffuser => {
                        Box::new(DiffuserSampler::new(diffuser?, config.generator.sampler()))
                    }
                    // The straight line over the diffuser's hierarchy, or the paper's.
                    _ => Box::new(StraightLine::new(diffuser.map_or_else(
                        |_| DiffuserConfig::default().hierarchy,
                        |d| d.config().hierarchy.clone(),
                    ))),
                };
                let generator = SubgoalGenerator::checked(
                    sampler,
                    reach,
                    config.generator.clone(),
                    config.horizon(),
                );
                Box::new(GeneratorSource::new(generator, config.stall_progress))
            }
        };
        Ok(Box::new(SubgoalPlanner::new(
            self.name(),
            source,
            tracker,
            config.regenerate_every,
        )))
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let known: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                Error::Config(format!(
                    "unknown method `{name}` (known: {})",
                    known.join(", ")
                ))
            })
    }
}

/// The trained models a method may need.
#[derive(Clone, Default)]
pub struct Models {
    /// The subgoal diffuser.
    pub diffuser: Option<Arc<SubgoalDiffuser>>,
    /// The reachability model.
    pub reachability: Option<Arc<ReachabilityModel>>,
    /// The Diffusion Policy baseline.
    pub policy: Option<Arc<DiffusionPolicy>>,
    /// The Decision Diffuser baseline.
    pub decision: Option<Arc<DecisionDiffuser>>,
}

impl Models {
    /// The models in `dir` (a training run or a shipped export: `dir/diffuser`,
    /// `dir/reachability`, `dir/diffusion-policy`, `dir/decision-diffuser`), loading only those
    /// `method` needs.
    pub fn load(dir: &Path, method: Method) -> Result<Self> {
        let device = Device::Cpu;
        let mut models = Self::default();
        for &folder in method.folders() {
            let path = dir.join(folder);
            match folder {
                "diffuser" => {
                    models.diffuser = Some(Arc::new(SubgoalDiffuser::load(&path, &device)?))
                }
                "reachability" => {
                    models.reachability = Some(Arc::new(ReachabilityModel::load(&path, &device)?))
                }
                "diffusion-policy" => {
                    models.policy = Some(Arc::new(DiffusionPolicy::load(&path, &device)?))
                }
                _ => models.decision = Some(Arc::new(DecisionDiffuser::load(&path, &device)?)),
            }
        }
        Ok(models)
    }

    /// The baseline `model` (called `name` in errors), if loaded and for states of
    /// `state_dim` values.
    fn baseline<B: Learned>(
        &self,
        model: &Option<Arc<B>>,
        name: &str,
        state_dim: usize,
    ) -> Result<Arc<B>> {
        let model = model
            .clone()
            .ok_or_else(|| Error::Models(format!("this method needs a trained {name}")))?;
        let d = model.normalizers().keypoints.dim();
        if d != state_dim {
            return Err(Error::Models(format!(
                "the {name} reads states of {d} values, the task's have {state_dim}"
            )));
        }
        Ok(model)
    }

    fn diffuser(&self, state_dim: usize) -> Result<Arc<SubgoalDiffuser>> {
        let model = self
            .diffuser
            .clone()
            .ok_or_else(|| Error::Models("this method needs a trained subgoal diffuser".into()))?;
        let d = model.config().unet.state_dim;
        if d != state_dim {
            return Err(Error::Models(format!(
                "the diffuser takes states of {d} values, the task's have {state_dim}"
            )));
        }
        Ok(model)
    }

    fn reachability(&self, state_dim: usize) -> Result<Arc<ReachabilityModel>> {
        let model = self.reachability.clone().ok_or_else(|| {
            Error::Models("this method needs a trained reachability model".into())
        })?;
        if model.state_dim() != state_dim {
            return Err(Error::Models(format!(
                "the reachability model takes states of {} values, the task's have {state_dim}",
                model.state_dim()
            )));
        }
        Ok(model)
    }
}
