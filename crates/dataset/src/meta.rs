//! `DatasetMeta`: what a dataset was collected with, stored in the safetensors header.

use std::collections::HashMap;

/// The `format` value of every dataset file.
pub const FORMAT: &str = "subdiff-dataset";
/// The format version this build writes and reads: 2 since the scenes' planes are rows of
/// `obstacles` (version 1 left them out, so its scenes are not the simulator's).
pub const FORMAT_VERSION: u32 = 2;

/// How a dataset was collected.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetMeta {
    /// The task's name (`rope`, `notebook`).
    pub task: String,
    /// The physics timestep, seconds.
    pub timestep: f64,
    /// Physics steps per control step.
    pub substeps: usize,
    /// The collection seed; trajectory i derives its own stream from (seed, i).
    pub seed: u64,
    /// The keypoint site names, in keypoint order (K of them).
    pub keypoint_names: Vec<String>,
    /// The fingerprint of the simulation model collected on (`Model::fingerprint` of
    /// subdiff-dynamics), if recorded; trained models carry it on.
    pub model: Option<String>,
    /// The collecting policy's settings where they are not the paper's random policy (for
    /// example `turn_fraction = 0.3`); `None`: the paper's policy (every file before the
    /// setting existed).
    pub policy: Option<String>,
}

impl DatasetMeta {
    /// The header entries.
    pub(crate) fn to_header(&self) -> HashMap<String, String> {
        let mut header = HashMap::from([
            ("format".into(), FORMAT.into()),
            ("format_version".into(), FORMAT_VERSION.to_string()),
            ("task".into(), self.task.clone()),
            ("timestep".into(), self.timestep.to_string()),
            ("substeps".into(), self.substeps.to_string()),
            ("seed".into(), self.seed.to_string()),
            ("keypoint_names".into(), self.keypoint_names.join(",")),
        ]);
        if let Some(model) = &self.model {
            header.insert("model".into(), model.clone());
        }
        if let Some(policy) = &self.policy {
            header.insert("policy".into(), policy.clone());
        }
        header
    }

    /// Parses and checks the header entries; the error says what is missing or wrong.
    pub(crate) fn from_header(header: &HashMap<String, String>) -> Result<Self, String> {
        let get = |key: &str| {
            header
                .get(key)
                .ok_or_else(|| format!("the header has no `{key}`"))
        };
        let parse = |key: &str| -> Result<f64, String> {
            get(key)?
                .parse()
                .map_err(|_| format!("header `{key}` is not a number: {:?}", header[key]))
        };
        if get("format")? != FORMAT {
            return Err(format!(
                "not a {FORMAT} file (format = {:?})",
                header["format"]
            ));
        }
        let version = get("format_version")?;
        if version != &FORMAT_VERSION.to_string() {
            return Err(format!(
                "format version {version}; this build reads version {FORMAT_VERSION} (version 1 \
                 left the scenes' planes out: collect the dataset again)"
            ));
        }
        let whole = |key: &str| -> Result<u64, String> {
            get(key)?
                .parse()
                .map_err(|_| format!("header `{key}` is not a whole number: {:?}", header[key]))
        };
        let meta = Self {
            task: get("task")?.clone(),
            timestep: parse("timestep")?,
            substeps: whole("substeps")? as usize,
            seed: whole("seed")?,
            keypoint_names: get("keypoint_names")?
                .split(',')
                .map(str::to_string)
                .collect(),
            model: header.get("model").cloned(),
            policy: header.get("policy").cloned(),
        };
        meta.validate()?;
        Ok(meta)
    }

    /// The fields in which `other` differs from this meta, each as `name: ours vs theirs`.
    pub fn differences(&self, other: &Self) -> Vec<String> {
        let mut differences = Vec::new();
        let mut compare = |name: &str, ours: String, theirs: String| {
            if ours != theirs {
                differences.push(format!("{name}: {ours} vs {theirs}"));
            }
        };
        compare("task", self.task.clone(), other.task.clone());
        compare(
            "timestep",
            self.timestep.to_string(),
            other.timestep.to_string(),
        );
        compare(
            "substeps",
            self.substeps.to_string(),
            other.substeps.to_string(),
        );
        compare("seed", self.seed.to_string(), other.seed.to_string());
        compare(
            "keypoint_names",
            self.keypoint_names.join(","),
            other.keypoint_names.join(","),
        );
        let model = |m: &Option<String>| m.clone().unwrap_or_else(|| "unrecorded".into());
        compare("model", model(&self.model), model(&other.model));
        let policy = |p: &Option<String>| p.clone().unwrap_or_else(|| "the paper's".into());
        compare("policy", policy(&self.policy), policy(&other.policy));
        differences
    }

    /// Checks the fields.
    pub(crate) fn validate(&self) -> Result<(), String> {
        if self.task.is_empty() {
            return Err("the task name is empty".into());
        }
        if !(self.timestep.is_finite() && self.timestep > 0.0) || self.substeps == 0 {
            return Err(format!(
                "timestep {} and substeps {} must be positive",
                self.timestep, self.substeps
            ));
        }
        if self.keypoint_names.is_empty()
            || self
                .keypoint_names
                .iter()
                .any(|n| n.is_empty() || n.contains(','))
        {
            return Err(format!(
                "keypoint names must be non-empty and free of commas: {:?}",
                self.keypoint_names
            ));
        }
        Ok(())
    }
}
