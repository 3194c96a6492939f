//! The table's rows on disk: one small CSV file per unit of work (a task, a test set, a
//! method and a seed), `<out>/<task>/<set>/<method>/seed<s>.csv`, one row per pair. No two
//! shards write the same file, so rows from separate processes and machines merge by copying.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use subdiff_files::{Lock, is_temporary};
use subdiff_nn::KernelLevel;

use crate::variant::Variant;

/// The header of every row file.
const HEADER: &str = "pair,min_distance_cm,final_distance_cm,success,diverged,kernels,key";

/// Columns that row files from older checkouts lack, and the value each such row reads as:
/// never diverged, and made at `x86-64-v4` (every row before the column was).
const ADDED_COLUMNS: [(&str, &str); 2] = [("diverged", "false"), ("kernels", "x86-64-v4")];

/// One episode's row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The pair's name.
    pub pair: String,
    /// The episode's score, the minimum distance to the goal (cm).
    pub min_distance_cm: f64,
    /// The distance at the end (cm).
    pub final_distance_cm: f64,
    /// The task's success checks, if it has any.
    pub success: Option<bool>,
    /// Whether a command drove the simulation to diverge, ending the episode early.
    pub diverged: bool,
    /// The SIMD level of the matrix products that made it (also in its key).
    pub kernels: KernelLevel,
    /// The key of all that decides the episode ([`crate::store`]): a row whose key is not
    /// today's is stale.
    pub key: String,
}

/// One unit of work: a row's episodes on a task's test set at one seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The task.
    pub task: String,
    /// The test set (`authored`, or the suffix of `assets/testsets/<task>-<set>.toml`).
    pub set: String,
    /// The table's row.
    pub variant: &'static Variant,
    /// The seed, added to each pair's own.
    pub seed: u64,
}

impl Unit {
    /// Its row file under `out`.
    pub fn path(&self, out: &Path) -> PathBuf {
        out.join(&self.task)
            .join(&self.set)
            .join(self.variant.name)
            .join(format!("seed{}.csv", self.seed))
    }

    /// Its lock (`seed<s>.lock` beside its row file): one process runs a unit at a time. With
    /// `wait`, waits for another holder; without, `None` if there is one.
    pub fn lock(&self, out: &Path, wait: bool) -> Result<Option<Lock>> {
        let path = self.path(out).with_extension("lock");
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let lock = if wait {
            Lock::take(&path).map(Some)
        } else {
            Lock::try_take(&path)
        };
        lock.with_context(|| format!("locking {}", path.display()))
    }

    /// Every unit whose row file is under `out`, in path order.
    pub fn all(out: &Path) -> Result<Vec<Unit>> {
        let mut units = Vec::new();
        for task in folders(out)? {
            for set in folders(&out.join(&task))? {
                for name in folders(&out.join(&task).join(&set))? {
                    let dir = out.join(&task).join(&set).join(&name);
                    let variant = Variant::by_name(&name)
                        .with_context(|| format!("{}: not a table row's folder", dir.display()))?;
                    let mut seeds = Vec::new();
                    for entry in read_dir(&dir)? {
                        let name = entry.file_name().to_string_lossy().into_owned();
                        let seed = name
                            .strip_prefix("seed")
                            .and_then(|s| s.strip_suffix(".csv"))
                            .and_then(|s| s.parse::<u64>().ok());
                        match seed {
                            Some(seed) => seeds.push(seed),
                            None if name.ends_with(".lock") || is_temporary(&name) => {}
                            None => {
                                bail!("{}: not a row file (seed<s>.csv)", dir.join(name).display())
                            }
                        }
                    }
                    seeds.sort_unstable();
                    units.extend(seeds.into_iter().map(|seed| Unit {
                        task: task.clone(),
                        set: set.clone(),
                        variant,
                        seed,
                    }));
                }
            }
        }
        Ok(units)
    }
}

/// The sub-folders of `dir` by name, sorted (none if it does not exist).
fn folders(dir: &Path) -> Result<Vec<String>> {
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut names: Vec<String> = read_dir(dir)?
        .into_iter()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    Ok(names)
}

fn read_dir(dir: &Path) -> Result<Vec<std::fs::DirEntry>> {
    std::fs::read_dir(dir)
        .and_then(|entries| entries.collect::<std::io::Result<Vec<_>>>())
        .with_context(|| format!("reading {}", dir.display()))
}

/// The rows of the file at `path`; none if it does not exist.
pub fn read(path: &Path) -> Result<Vec<Row>> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(err) => return Err(err).with_context(|| format!("reading {}", path.display())),
    };
    let mut lines = text.lines();
    let columns = lines.next().and_then(columns).with_context(|| {
        format!(
            "{}: not a row file (its header is not `{HEADER}`)",
            path.display()
        )
    })?;
    lines
        .enumerate()
        .map(|(i, line)| {
            parse(line, &columns)
                .with_context(|| format!("{}, line {}: `{line}`", path.display(), i + 2))
        })
        .collect()
}

/// For each of [`HEADER`]'s columns, where `header` has it (none: an added column it lacks);
/// none unless `header` is today's or an older one.
fn columns(header: &str) -> Option<Vec<Option<usize>>> {
    let names: Vec<&str> = header.split(',').collect();
    let columns: Vec<Option<usize>> = HEADER
        .split(',')
        .map(|column| names.iter().position(|&name| name == column))
        .collect();
    let lacking_only_added = HEADER.split(',').zip(&columns).all(|(column, at)| {
        at.is_some() || ADDED_COLUMNS.iter().any(|(added, _)| *added == column)
    });
    let nothing_else = names.len() == columns.iter().flatten().count();
    (lacking_only_added && nothing_else).then_some(columns)
}

fn parse(line: &str, columns: &[Option<usize>]) -> Result<Row> {
    let fields: Vec<&str> = line.split(',').collect();
    let expected = columns.iter().flatten().count();
    anyhow::ensure!(
        fields.len() == expected,
        "{} fields, not {expected}",
        fields.len()
    );
    let field = |column: &str| -> &str {
        let at = HEADER
            .split(',')
            .position(|c| c == column)
            .expect("a column of HEADER");
        match columns[at] {
            Some(i) => fields[i],
            None => {
                ADDED_COLUMNS
                    .iter()
                    .find(|(c, _)| *c == column)
                    .expect("an added column")
                    .1
            }
        }
    };
    let number = |text: &str| -> Result<f64> {
        let value: f64 = text
            .parse()
            .with_context(|| format!("`{text}` is not a number"))?;
        anyhow::ensure!(value.is_finite(), "`{text}` is not finite");
        Ok(value)
    };
    let success = match field("success") {
        "" => None,
        "true" => Some(true),
        "false" => Some(false),
        other => bail!("success `{other}` is not true, false or empty"),
    };
    let diverged = match field("diverged") {
        "true" => true,
        "false" => false,
        other => bail!("diverged `{other}` is not true or false"),
    };
    Ok(Row {
        pair: field("pair").to_string(),
        min_distance_cm: number(field("min_distance_cm"))?,
        final_distance_cm: number(field("final_distance_cm"))?,
        success,
        diverged,
        kernels: field("kernels").parse().map_err(anyhow::Error::msg)?,
        key: field("key").to_string(),
    })
}

/// Writes `rows` to `path` atomically (its folders created), as many digits as make each
/// number read back the same.
pub fn write(path: &Path, rows: &[Row]) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut text = format!("{HEADER}\n");
    for row in rows {
        anyhow::ensure!(
            !row.pair.contains(',') && !row.pair.contains('\n'),
            "pair name `{}` holds a comma or a line break",
            row.pair
        );
        let success = row.success.map_or(String::new(), |s| s.to_string());
        text += &format!(
            "{},{},{},{success},{},{},{}\n",
            row.pair,
            row.min_distance_cm,
            row.final_distance_cm,
            row.diverged,
            row.kernels.name(),
            row.key
        );
    }
    subdiff_files::write(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_read_back_bit_for_bit_and_bad_files_name_their_line() {
        let dir = tempfile::tempdir().unwrap();
        let unit = Unit {
            task: "rope".into(),
            set: "authored".into(),
            variant: Variant::by_name("mppi").unwrap(),
            seed: 2,
        };
        let path = unit.path(dir.path());
        let rows = vec![
            Row {
                pair: "circle".into(),
                min_distance_cm: 0.1 + 0.2,
                final_distance_cm: 1.0 / 3.0,
                success: None,
                diverged: false,
                kernels: KernelLevel::X86V3,
                key: "ab12".into(),
            },
            Row {
                pair: "hairpin".into(),
                min_distance_cm: 7.0,
                final_distance_cm: 8.5,
                success: Some(false),
                diverged: true,
                kernels: KernelLevel::X86V4,
                key: "cd34".into(),
            },
        ];
        write(&path, &rows).unwrap();
        assert_eq!(read(&path).unwrap(), rows);
        assert_eq!(Unit::all(dir.path()).unwrap(), [unit]);
        assert!(read(&dir.path().join("missing.csv")).unwrap().is_empty());

        // Rows written before the `diverged` column read as never diverged, and rows written
        // before the `kernels` column as made at x86-64-v4.
        for header in [
            "pair,min_distance_cm,final_distance_cm,success,key",
            "pair,min_distance_cm,final_distance_cm,success,diverged,key",
        ] {
            let line = if header.contains("diverged") {
                "hairpin,7,8.5,false,false,cd34"
            } else {
                "hairpin,7,8.5,false,cd34"
            };
            std::fs::write(&path, format!("{header}\n{line}\n")).unwrap();
            let old = read(&path).unwrap();
            assert_eq!(old.len(), 1);
            assert!(!old[0].diverged && old[0].success == Some(false) && old[0].key == "cd34");
            assert_eq!(old[0].kernels, KernelLevel::X86V4);
        }

        // A header of unknown columns, or missing one that was always there, is refused.
        for header in [
            "pair,min_distance_cm,final_distance_cm,success,key,extra",
            "pair,min_distance_cm,success,key",
        ] {
            std::fs::write(&path, format!("{header}\n")).unwrap();
            let message = format!("{:#}", read(&path).unwrap_err());
            assert!(message.contains("not a row file"), "{message}");
        }

        std::fs::write(&path, format!("{HEADER}\ncircle,1.0,2.0,,false,avx9,ab\n")).unwrap();
        let message = format!("{:#}", read(&path).unwrap_err());
        assert!(
            message.contains("`avx9` is not a kernel level"),
            "{message}"
        );

        std::fs::write(
            &path,
            format!("{HEADER}\ncircle,1.0,NaN,,false,x86-64-v3,ab\n"),
        )
        .unwrap();
        let message = format!("{:#}", read(&path).unwrap_err());
        assert!(
            message.contains("seed2.csv, line 2") && message.contains("not finite"),
            "{message}"
        );
    }
}
