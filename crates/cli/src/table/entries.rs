//! The rows of Table 1 that exist: a method, the planner config it runs with (an ablation's
//! file read over the base config) and the paper's numbers.

use std::path::PathBuf;

use anyhow::{Context, Result};
use subdiff_planner::{Method, PlannerConfig};

/// One row of the table.
#[derive(Debug, PartialEq)]
pub struct Entry {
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
}

/// Every row, in the table's order.
pub const ENTRIES: [Entry; 10] = [
    Entry {
        name: "subgoal-diffuser",
        label: "Ours (Subgoal Diffuser)",
        method: Method::SubgoalDiffuser,
        overlay: None,
        models: None,
        paper: Some(["2.2 ± 0.9", "1.6 ± 2.4"]),
    },
    Entry {
        name: "diffusion-policy",
        label: "Diffusion Policy",
        method: Method::DiffusionPolicy,
        overlay: None,
        models: None,
        paper: Some(["10 ± 6", "7.9 ± 3.5"]),
    },
    Entry {
        name: "decision-diffuser",
        label: "Decision Diffuser",
        method: Method::DecisionDiffuser,
        overlay: None,
        models: None,
        paper: Some(["7.6 ± 1.7", "56 ± 9"]),
    },
    Entry {
        name: "mppi",
        label: "MPPI",
        method: Method::Mppi,
        overlay: None,
        models: None,
        paper: Some(["6.3 ± 5.4", "3.1 ± 4.0"]),
    },
    Entry {
        name: "receding-horizon",
        label: "Ours w/ fixed # subgoals + receding horizon",
        method: Method::SubgoalDiffuser,
        overlay: Some("ablations/receding-horizon.toml"),
        models: Some("ablations/receding-horizon"),
        paper: Some(["3.4 ± 1.8", "3.1 ± 4.0"]),
    },
    Entry {
        name: "fixed-horizon",
        label: "Ours w/ fixed # subgoals + fixed horizon",
        method: Method::SubgoalDiffuser,
        overlay: Some("ablations/fixed-horizon.toml"),
        models: Some("ablations/finest-level"),
        paper: Some(["3.6 ± 1.8", "8.7 ± 12"]),
    },
    Entry {
        name: "no-coarse-to-fine",
        label: "Ours w/o coarse-to-fine",
        method: Method::SubgoalDiffuser,
        overlay: None,
        models: Some("ablations/no-coarse-to-fine"),
        paper: Some(["2.5 ± 0.7", "9.5 ± 9.6"]),
    },
    Entry {
        name: "no-redistribution",
        label: "Ours w/o subgoal redistribution",
        method: Method::SubgoalDiffuser,
        overlay: Some("ablations/no-redistribution.toml"),
        models: None,
        paper: Some(["2.6 ± 0.8", "2.4 ± 3.4"]),
    },
    Entry {
        name: "straight-line",
        label: "Ours' loop, straight-line subgoals (control)",
        method: Method::StraightLine,
        overlay: None,
        models: None,
        paper: None,
    },
    Entry {
        name: "oracle",
        label: "MPPI on the goal script's states (oracle)",
        method: Method::Oracle,
        overlay: None,
        models: None,
        paper: None,
    },
];

impl Entry {
    /// The row called `name`.
    pub fn by_name(name: &str) -> Result<&'static Entry> {
        ENTRIES.iter().find(|e| e.name == name).with_context(|| {
            let known: Vec<&str> = ENTRIES.iter().map(|e| e.name).collect();
            format!("no table row `{name}` (known: {})", known.join(", "))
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
        let shipped = crate::eval::shipped_models(task);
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

    /// Its position in the table.
    pub fn order(&self) -> usize {
        ENTRIES.iter().position(|e| e == self).unwrap_or(usize::MAX)
    }
}

/// Parses `--methods`' names.
pub fn parse(name: &str) -> Result<&'static Entry, String> {
    Entry::by_name(name).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use subdiff_planner::Resolution;

    use super::*;

    #[test]
    fn every_row_reads_its_config_and_the_ablation_differs_only_where_it_says() {
        let base = [subdiff_tasks::assets_dir().join("configs/planner.toml")];
        let ours = ENTRIES[0].config(&base).unwrap();
        for entry in &ENTRIES {
            let config = entry.config(&base).unwrap();
            assert_eq!(config.mppi, ours.mppi, "{}: the same tracker", entry.name);
        }
        let ablation = Entry::by_name("no-redistribution")
            .unwrap()
            .config(&base)
            .unwrap();
        assert!(ours.generator.redistribution && !ablation.generator.redistribution);
        let mut same = ablation.clone();
        same.generator.redistribution = true;
        assert_eq!(same, ours);
        let receding = Entry::by_name("receding-horizon")
            .unwrap()
            .config(&base)
            .unwrap();
        assert!(receding.generator.receding_horizon && !ours.generator.receding_horizon);
        let fixed = Entry::by_name("fixed-horizon")
            .unwrap()
            .config(&base)
            .unwrap();
        assert_eq!(fixed.generator.resolution, Resolution::Fixed(1));
        let mut same = fixed.clone();
        same.generator.resolution = ours.generator.resolution;
        assert_eq!(same, ours);
        // The ablations with models of their own read them from a folder of the task's.
        let own = Entry::by_name("no-coarse-to-fine").unwrap();
        assert!(
            own.models("rope")
                .ends_with("rope/ablations/no-coarse-to-fine")
        );
        assert!(ENTRIES[0].models("rope").ends_with("checkpoints/rope"));
        assert!(
            Entry::by_name("ours")
                .unwrap_err()
                .to_string()
                .contains("known: subgoal-diffuser")
        );
    }

    #[test]
    fn the_notebooks_own_settings_are_read_for_ours_rows_alone() {
        use subdiff_planner::chosen_config_files as chosen_planner_files;

        let rope = |e: &Entry| e.config(&chosen_planner_files("rope", e.method)).unwrap();
        let notebook = |e: &Entry| {
            e.config(&chosen_planner_files("notebook", e.method))
                .unwrap()
        };
        let row = |name| Entry::by_name(name).unwrap();
        // Ours on the notebook runs its levels over the episode's time; on the rope it does not.
        assert!(notebook(&ENTRIES[0]).generator.receding_horizon);
        assert!(!rope(&ENTRIES[0]).generator.receding_horizon);
        // The rows of other methods keep the base config on both tasks, so their keys do too.
        for name in ["mppi", "straight-line", "oracle", "diffusion-policy"] {
            assert_eq!(notebook(row(name)), rope(row(name)), "{name}");
        }
        // The fixed-horizon ablation runs from the current state to the goal whatever Ours does.
        let fixed = notebook(row("fixed-horizon"));
        assert!(!fixed.generator.receding_horizon);
        assert_eq!(fixed, rope(row("fixed-horizon")));
        let mut same = notebook(row("no-coarse-to-fine"));
        assert_eq!(same, notebook(&ENTRIES[0]));
        same.generator.receding_horizon = false;
        assert_eq!(same, rope(&ENTRIES[0]));
    }
}
