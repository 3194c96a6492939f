//! Config files read over a base, field by field: a task's own settings of Ours over
//! `planner.toml`, an ablation's file over those, a training config over `default.toml`.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::config::PlannerConfig;
use crate::error::{Error, Result};
use crate::method::Method;

/// The config of `layers`, each file read over the ones before it: tables merge key by key,
/// any other value replaces, and a field no file sets is the library's default. A file that
/// cannot be read or parsed is named in the error; an invalid result is named by the last file.
pub fn read_layers<T: DeserializeOwned>(layers: &[PathBuf]) -> Result<T> {
    read_layers_with_old(layers, &[])
}

/// A field that configs written before a change name differently, or hold no more: in the
/// table at `table` (a path of keys from the top), the key `name`.
#[derive(Debug, Clone, Copy)]
pub struct OldField {
    /// The table holding the field.
    pub table: &'static [&'static str],
    /// Its old name.
    pub name: &'static str,
    /// What became of it.
    pub now: Now,
}

/// What became of an [`OldField`].
#[derive(Debug, Clone, Copy)]
pub enum Now {
    /// It is read under this name.
    Named(&'static str),
    /// It is no longer read; a file that sets it is refused with this advice.
    Gone(&'static str),
}

impl OldField {
    /// Moves one file's old key to its new name, or refuses it if it is gone; refuses a file
    /// that sets both the old and the new name.
    fn apply(&self, config: &mut toml::Table) -> std::result::Result<(), String> {
        let mut table = config;
        for key in self.table {
            match table.get_mut(*key) {
                Some(toml::Value::Table(inner)) => table = inner,
                _ => return Ok(()),
            }
        }
        let Some(value) = table.remove(self.name) else {
            return Ok(());
        };
        let (at, old) = (self.table.join("."), self.name);
        match self.now {
            Now::Gone(advice) => Err(format!("`{at}.{old}` is no longer read: {advice}")),
            Now::Named(new) if table.contains_key(new) => Err(format!(
                "`{at}.{old}` and `{at}.{new}` set one field (`{old}` is its old name): keep `{new}`"
            )),
            Now::Named(new) => {
                table.insert(new.to_string(), value);
                Ok(())
            }
        }
    }
}

/// [`read_layers`], each file's [`OldField`]s of `old` read under their new names (or the file
/// refused where one is gone) before the files merge, so that an old file over a new base
/// sets the field it meant.
pub fn read_layers_with_old<T: DeserializeOwned>(
    layers: &[PathBuf],
    old: &[OldField],
) -> Result<T> {
    let Some(top) = layers.last() else {
        return Err(Error::Config("no config file to read".into()));
    };
    let mut config = toml::Table::new();
    for layer in layers {
        let mut file = table(layer)?;
        for field in old {
            field
                .apply(&mut file)
                .map_err(|problem| Error::ConfigFile {
                    path: layer.clone(),
                    problem,
                })?;
        }
        overlay(&mut config, file);
    }
    config
        .try_into()
        .map_err(|e: toml::de::Error| Error::ConfigFile {
            path: top.clone(),
            problem: e.to_string(),
        })
}

/// The files of the project's chosen planner config for `method` on `task`:
/// `assets/configs/planner.toml`, then for the Subgoal Diffuser (Ours and its ablations) the
/// task's own settings of it, `planner-<task>.toml` beside it, where the task has them.
pub fn chosen_config_files(task: &str, method: Method) -> Vec<PathBuf> {
    let configs = subdiff_tasks::assets_dir().join("configs");
    let own = configs.join(format!("planner-{task}.toml"));
    let mut files = vec![configs.join("planner.toml")];
    files.extend((method == Method::SubgoalDiffuser && own.exists()).then_some(own));
    files
}

impl PlannerConfig {
    /// Reads and checks the config file at `path`.
    pub fn read(path: &Path) -> Result<Self> {
        read_planner_layers(&[path.to_path_buf()])
    }
}

/// The planner config of `layers` ([`read_layers`]), validated.
pub fn read_planner_layers(layers: &[PathBuf]) -> Result<PlannerConfig> {
    let config: PlannerConfig = read_layers(layers)?;
    config.validate().map_err(|e| Error::ConfigFile {
        path: layers.last().cloned().unwrap_or_default(),
        problem: e.to_string(),
    })?;
    Ok(config)
}

fn table(path: &Path) -> Result<toml::Table> {
    let problem = |problem: String| Error::ConfigFile {
        path: path.to_path_buf(),
        problem,
    };
    let text = std::fs::read_to_string(path).map_err(|e| problem(e.to_string()))?;
    toml::from_str(&text).map_err(|e: toml::de::Error| problem(format!("invalid TOML: {e}")))
}

/// Writes `top` over `base`: tables merge key by key, any other value replaces.
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(below)), toml::Value::Table(above)) => overlay(below, above),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_layer_is_read_over_the_ones_before_it_field_by_field() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, text: &str| {
            let path = dir.path().join(name);
            std::fs::write(&path, text).unwrap();
            path
        };
        let base = write("base.toml", "[mppi]\ntemperature = 0.5\nhorizon = 12\n");
        let task = write("task.toml", "[generator]\nreceding_horizon = true\n");
        let row = write("row.toml", "[mppi]\ntemperature = 0.25\n");
        let config = read_planner_layers(&[base.clone(), task.clone(), row]).unwrap();
        // The last file's temperature, the base's horizon, the task's source, and the
        // library's default where no file speaks.
        assert_eq!((config.mppi.temperature, config.mppi.horizon), (0.25, 12));
        assert!(config.generator.receding_horizon);
        let defaults = PlannerConfig::default();
        assert_eq!(config.generator.chains, defaults.generator.chains);
        assert_eq!(
            read_planner_layers(std::slice::from_ref(&base))
                .unwrap()
                .mppi
                .temperature,
            0.5
        );

        // A broken file is named, and so is the top file of an invalid whole.
        let broken = write("broken.toml", "[mppi\n");
        let err = read_planner_layers(&[base.clone(), broken])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("broken.toml") && err.contains("invalid TOML"),
            "{err}"
        );
        let bad = write("bad.toml", "[mppi]\nhorizon = \"long\"\n");
        let err = read_planner_layers(&[base, bad]).unwrap_err().to_string();
        assert!(err.contains("bad.toml"), "{err}");
    }

    #[test]
    fn a_renamed_field_reads_under_its_old_name_over_a_base_with_the_new_one() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, text: &str| {
            let path = dir.path().join(name);
            std::fs::write(&path, text).unwrap();
            path
        };
        let renamed = [OldField {
            table: &["mppi"],
            name: "steps_ahead",
            now: Now::Named("horizon"),
        }];
        let base = write("base.toml", "[mppi]\nhorizon = 12\n");
        let old = write("old.toml", "[mppi]\nsteps_ahead = 7\n");
        let config: PlannerConfig =
            read_layers_with_old(&[base.clone(), old.clone()], &renamed).unwrap();
        assert_eq!(config.mppi.horizon, 7);
        // Without the rename, the old name is an unknown field.
        assert!(read_layers::<PlannerConfig>(&[base.clone(), old.clone()]).is_err());
        // One file with both names is refused, by name.
        let both = write("both.toml", "[mppi]\nsteps_ahead = 7\nhorizon = 8\n");
        let err = read_layers_with_old::<PlannerConfig>(&[base.clone(), both], &renamed)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("both.toml") && err.contains("mppi.steps_ahead"),
            "{err}"
        );
        // A field that is gone is refused with its advice, the file named.
        let gone = [OldField {
            now: Now::Gone("delete the line"),
            ..renamed[0]
        }];
        let err = read_layers_with_old::<PlannerConfig>(&[base, old], &gone)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("old.toml")
                && err.contains("`mppi.steps_ahead` is no longer read: delete the line"),
            "{err}"
        );
    }
}
