//! Table 1's rows as variants: a method, the planner config it runs with (an ablation's file
//! read over the base config), the models it loads and the paper's numbers. What a row runs is
//! read here and nowhere else: the command line's `eval` and `table` and the Python package
//! build their planners through [`Variant::planner`] or [`planner`].

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use subdiff_planner::{Method, PlannerConfig};
use subdiff_tasks::{Planner, Task};

use crate::provenance;

/// One row of the table.
#[derive(Debug, PartialEq)]
pub struct Variant {
    /// Its name on the command line and in the rows' folders.
    pub name: &'static str,
    /// Its label in the table.
    pub label: &'static str,
    /// The planner.
    pub method: Method,
    /// The ablation's config in `assets/configs/`, read over the base planner config.
    pub overlay: Option<&'static str>,
    /// The ablation's own models, a folder of `assets/checkpoints/<task>/` (none: the task's
    /// shipped models, Ours').
    pub models: Option<&'static str>,
    /// The paper's Table 1, rope then notebook (mean ± std, cm, as printed), if it has the row.
    pub paper: Option<[&'static str; 2]>,
    /// What it changes from Ours on the rope (the base config alone): `method`, the planner
    /// config's `section.field`s its overlay sets to other values, `models` if it loads its own.
    /// A test holds each row to it.
    pub differs: &'static [&'static str],
}

/// Every row, in the table's order.
pub const VARIANTS: [Variant; 10] = [
    Variant {
        name: "subgoal-diffuser",
        label: "Ours (Subgoal Diffuser)",
        method: Method::SubgoalDiffuser,
        overlay: None,
        models: None,
        paper: Some(["2.2 ± 0.9", "1.6 ± 2.4"]),
        differs: &[],
    },
    Variant {
        name: "diffusion-policy",
        label: "Diffusion Policy",
        method: Method::DiffusionPolicy,
        overlay: None,
        models: None,
        paper: Some(["10 ± 6", "7.9 ± 3.5"]),
        differs: &["method"],
    },
    Variant {
        name: "decision-diffuser",
        label: "Decision Diffuser",
        method: Method::DecisionDiffuser,
        overlay: None,
        models: None,
        paper: Some(["7.6 ± 1.7", "56 ± 9"]),
        differs: &["method"],
    },
    Variant {
        name: "mppi",
        label: "MPPI",
        method: Method::Mppi,
        overlay: None,
        models: None,
        paper: Some(["6.3 ± 5.4", "3.1 ± 4.0"]),
        differs: &["method"],
    },
    Variant {
        name: "receding-horizon",
        label: "Ours w/ fixed # subgoals + receding horizon",
        method: Method::SubgoalDiffuser,
        overlay: Some("ablations/receding-horizon.toml"),
        models: Some("ablations/receding-horizon"),
        paper: Some(["3.4 ± 1.8", "3.1 ± 4.0"]),
        differs: &["generator.receding_horizon", "models"],
    },
    Variant {
        name: "fixed-horizon",
        label: "Ours w/ fixed # subgoals + fixed horizon",
        method: Method::SubgoalDiffuser,
        overlay: Some("ablations/fixed-horizon.toml"),
        models: Some("ablations/finest-level"),
        paper: Some(["3.6 ± 1.8", "8.7 ± 12"]),
        differs: &["generator.resolution", "models"],
    },
    Variant {
        name: "no-coarse-to-fine",
        label: "Ours w/o coarse-to-fine",
        method: Method::SubgoalDiffuser,
        overlay: None,
        models: Some("ablations/no-coarse-to-fine"),
        paper: Some(["2.5 ± 0.7", "9.5 ± 9.6"]),
        differs: &["models"],
    },
    Variant {
        name: "no-redistribution",
        label: "Ours w/o subgoal redistribution",
        method: Method::SubgoalDiffuser,
        overlay: Some("ablations/no-redistribution.toml"),
        models: None,
        paper: Some(["2.6 ± 0.8", "2.4 ± 3.4"]),
        differs: &["generator.redistribution"],
    },
    Variant {
        name: "straight-line",
        label: "Ours' loop, straight-line subgoals (control)",
        method: Method::StraightLine,
        overlay: None,
        models: None,
        paper: None,
        differs: &["method"],
    },
    Variant {
        name: "oracle",
        label: "MPPI on the goal script's states (oracle)",
        method: Method::Oracle,
        overlay: None,
        models: None,
        paper: None,
        differs: &["method"],
    },
];

impl Variant {
    /// The row called `name`.
    pub fn by_name(name: &str) -> Result<&'static Variant> {
        VARIANTS.iter().find(|e| e.name == name).with_context(|| {
            let known: Vec<&str> = VARIANTS.iter().map(|e| e.name).collect();
            format!(
                "unknown method `{name}`: not a row of Table 1 (known: {})",
                known.join(", ")
            )
        })
    }

    /// Its planner config: the files of `base`, each read over the ones before it, with its
    /// ablation's file read over them.
    pub fn config(&self, base: &[PathBuf]) -> Result<PlannerConfig> {
        let mut layers = base.to_vec();
        if let Some(overlay) = self.overlay {
            layers.push(subdiff_tasks::assets_dir().join("configs").join(overlay));
        }
        Ok(subdiff_planner::read_planner_layers(&layers)?)
    }

    /// Its models on `task`: `assets/checkpoints/<task>`, or its own folder there.
    pub fn models(&self, task: &str) -> PathBuf {
        let shipped = shipped_models(task);
        match self.models {
            Some(folder) => shipped.join(folder),
            None => shipped,
        }
    }

    /// Whether it runs by default on `task`: a row of Table 1 whose models are shipped in
    /// `assets/checkpoints/<task>`.
    pub fn by_default(&self, task: &str) -> bool {
        let shipped = self.models(task);
        self.paper.is_some()
            && self
                .method
                .folders()
                .iter()
                .all(|f| shipped.join(f).join("checkpoint.toml").exists())
    }

    /// Its planner config on `task` as the project chose it ([`chosen_config`]'s files), with
    /// its ablation's file read over them.
    pub fn chosen_config(&self, task: &str) -> Result<PlannerConfig> {
        self.config(&subdiff_planner::chosen_config_files(task, self.method))
    }

    /// Its planner on `task` with `config` and its own models, checked to be made for `task`
    /// ([`planner`]).
    pub fn planner(
        &self,
        task: &dyn Task,
        config: &PlannerConfig,
        threads: usize,
    ) -> Result<Box<dyn Planner>> {
        planner(
            task,
            self.method,
            config,
            &self.models(task.name()),
            threads,
        )
    }

    /// Its position in the table.
    pub fn order(&self) -> usize {
        VARIANTS
            .iter()
            .position(|e| e == self)
            .unwrap_or(usize::MAX)
    }
}

/// Parses a row's name (for a command line's `--methods`).
pub fn parse(name: &str) -> Result<&'static Variant, String> {
    Variant::by_name(name).map_err(|e| e.to_string())
}

/// The shipped models of a task: `assets/checkpoints/<task>`.
pub fn shipped_models(task: &str) -> PathBuf {
    subdiff_tasks::assets_dir().join("checkpoints").join(task)
}

/// The planner config at `path`, or the project's chosen one for `method` on `task`
/// ([`subdiff_planner::chosen_config_files`]).
pub fn chosen_config(task: &str, method: Method, path: Option<&Path>) -> Result<PlannerConfig> {
    match path {
        Some(path) => Ok(PlannerConfig::read(path)?),
        None => Ok(subdiff_planner::read_planner_layers(
            &subdiff_planner::chosen_config_files(task, method),
        )?),
    }
}

/// `method`'s planner on `task` with `config` and the models in `models_dir` (`threads`
/// rollout workers), the models refused if made for another task or simulation model.
pub fn planner(
    task: &dyn Task,
    method: Method,
    config: &PlannerConfig,
    models_dir: &Path,
    threads: usize,
) -> Result<Box<dyn Planner>> {
    let models = provenance::load_models(models_dir, method, task)?;
    Ok(method.planner(task.model(), config, &models, threads)?)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use serde_json::Value;

    use super::*;

    fn ours() -> &'static Variant {
        Variant::by_name("subgoal-diffuser").unwrap()
    }

    /// The `section.field`s (or top-level keys) where two configs differ.
    fn differing(a: &PlannerConfig, b: &PlannerConfig) -> BTreeSet<String> {
        let (a, b) = (
            serde_json::to_value(a).unwrap(),
            serde_json::to_value(b).unwrap(),
        );
        let (Value::Object(a), Value::Object(b)) = (a, b) else {
            panic!("a config is a table");
        };
        let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        let mut out = BTreeSet::new();
        for key in keys {
            match (a.get(key), b.get(key)) {
                (Some(Value::Object(x)), Some(Value::Object(y))) => {
                    let fields: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                    out.extend(
                        fields
                            .into_iter()
                            .filter(|f| x.get(*f) != y.get(*f))
                            .map(|f| format!("{key}.{f}")),
                    );
                }
                (x, y) if x != y => {
                    out.insert(key.clone());
                }
                _ => {}
            }
        }
        out
    }

    /// What `variant` changes from Ours on `task`, by the three fields that decide a row.
    fn changes(variant: &Variant, task: &str) -> BTreeSet<String> {
        let mut out = differing(
            &variant.chosen_config(task).unwrap(),
            &ours().chosen_config(task).unwrap(),
        );
        if variant.method != ours().method {
            out.insert("method".into());
        }
        if variant.models(task) != ours().models(task) {
            out.insert("models".into());
        }
        out
    }

    #[test]
    fn every_row_differs_from_ours_in_what_it_says_and_nothing_else() {
        // The notebook's own settings of Ours (planner-notebook.toml) may make a row equal to
        // Ours there where it differs on the rope, or differ where the row keeps the base.
        let notebook_own: BTreeSet<String> = differing(
            &ours().chosen_config("notebook").unwrap(),
            &ours().chosen_config("rope").unwrap(),
        );
        assert_eq!(
            notebook_own,
            BTreeSet::from(["generator.receding_horizon".to_string()])
        );
        for variant in &VARIANTS {
            let says: BTreeSet<String> = variant.differs.iter().map(|s| s.to_string()).collect();
            assert_eq!(
                changes(variant, "rope"),
                says,
                "{} on the rope",
                variant.name
            );
            let notebook = changes(variant, "notebook");
            assert!(
                notebook.is_subset(&says.union(&notebook_own).cloned().collect()),
                "{} on the notebook: {notebook:?}",
                variant.name
            );
            // The tracker is the same in every row.
            let config = variant.chosen_config("rope").unwrap();
            assert_eq!(config.mppi, ours().chosen_config("rope").unwrap().mppi);
        }
        assert_eq!(
            Variant::by_name("fixed-horizon")
                .unwrap()
                .chosen_config("notebook")
                .unwrap()
                .generator
                .resolution,
            subdiff_planner::Resolution::Fixed(1)
        );
    }

    #[test]
    fn rows_are_found_by_name_and_read_their_own_models() {
        let own = Variant::by_name("no-coarse-to-fine").unwrap();
        assert!(
            own.models("rope")
                .ends_with("rope/ablations/no-coarse-to-fine")
        );
        assert!(ours().models("rope").ends_with("checkpoints/rope"));
        assert!(
            Variant::by_name("ours")
                .unwrap_err()
                .to_string()
                .contains("unknown method `ours`: not a row of Table 1 (known: subgoal-diffuser")
        );
        assert_eq!(VARIANTS[0].order(), 0);
        // Ours runs its levels over the episode's time on the notebook, not on the rope.
        assert!(
            ours()
                .chosen_config("notebook")
                .unwrap()
                .generator
                .receding_horizon
        );
        assert!(
            !ours()
                .chosen_config("rope")
                .unwrap()
                .generator
                .receding_horizon
        );
    }
}
