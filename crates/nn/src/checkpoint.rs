//! Checkpoints: a folder with `tensors.safetensors` (weights, optimiser moments, normaliser:
//! f32, by name) and `checkpoint.toml` (format version, model kind, training step, the model's
//! own config as a `[config]` table, the [`KernelLevel`] it was trained at as `kernels` and,
//! when known, its [`Origin`] as an `[origin]` table).
//!
//! A model trained at one level loads and runs at any other: the file is the same, only the
//! last bits of what it computes differ. A *run* resumes only at the level it was trained at
//! ([`Trainer::open`](crate::Trainer::open)), since elsewhere it would not continue to the bits
//! of a run never stopped.
//!
//! A save replaces the folder's checkpoint whole or not at all, whenever it is stopped: the
//! tensors go to `tensors.next.safetensors` (which records their step), then `checkpoint.toml`
//! is replaced (the commit), then the tensors are moved into place. A load takes the tensors
//! that hold the TOML's step: the committed file, or the next one of a save stopped after its
//! commit. Each file is written through a temporary name ([`subdiff_files::write`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use sha2::{Digest, Sha256};

use crate::KernelLevel;
use crate::error::{NnError, Result};

/// The tensors' file, and the one a save writes before it commits.
const TENSORS: &str = "tensors.safetensors";
const NEXT: &str = "tensors.next.safetensors";

/// The key of the step in the tensors' metadata.
const STEP: &str = "step";

/// The format version this build writes and reads.
pub const CHECKPOINT_VERSION: i64 = 1;

/// What a model was trained for: the task of its dataset and the fingerprint of the MuJoCo
/// model the dataset was collected on (`subdiff_dynamics::Model::fingerprint`), so that a
/// model is never used on another task, or on a changed simulation, without being told.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    /// The task's name.
    pub task: String,
    /// The simulation model's fingerprint, if the dataset recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
}

impl Origin {
    /// The origin of a model trained for `task` on data collected on the model of fingerprint
    /// `model`.
    pub fn new(task: &str, model: Option<&str>) -> Self {
        Self {
            task: task.to_string(),
            model: model.map(str::to_string),
        }
    }

    /// The problem if what has this origin is used for `expected`: another task, or another
    /// model fingerprint (when both are known).
    pub fn mismatch(&self, expected: &Origin) -> Option<String> {
        if self.task != expected.task {
            return Some(format!(
                "made for the `{}` task, not `{}`",
                self.task, expected.task
            ));
        }
        match (&self.model, &expected.model) {
            (Some(ours), Some(theirs)) if ours != theirs => Some(format!(
                "made on another {} model (fingerprint {}…, this one {}…): the simulation \
                 changed since; retrain, or restore the model file",
                self.task,
                &ours[..ours.len().min(12)],
                &theirs[..theirs.len().min(12)]
            )),
            _ => None,
        }
    }
}

/// A loaded checkpoint.
#[derive(Debug)]
pub struct Checkpoint {
    /// The training step it was taken at.
    pub step: u64,
    /// The model's config, as TOML text (parse it with the model's config type).
    pub config: toml::Table,
    /// What the model was trained for, if recorded.
    pub origin: Option<Origin>,
    /// The kernel level it was trained at (none in checkpoints saved before it was recorded).
    pub kernels: Option<KernelLevel>,
    /// The tensors by name.
    pub tensors: BTreeMap<String, Tensor>,
}

impl Checkpoint {
    /// The scalars its tensors hold in all: the most a model rebuilt from it can need (see
    /// [`Params::with_limit`](crate::Params::with_limit)).
    pub fn scalars(&self) -> usize {
        self.tensors.values().map(Tensor::elem_count).sum()
    }

    /// Refuses this checkpoint (of folder `dir`) for data of origin `expected`, if its own
    /// recorded origin does not match.
    pub fn ensure_origin(&self, dir: &Path, expected: &Origin) -> Result<()> {
        match self.origin.as_ref().and_then(|o| o.mismatch(expected)) {
            Some(mismatch) => Err(problem(dir, mismatch)),
            None => Ok(()),
        }
    }

    /// The config parsed as the model's config type; the problem, if it does not parse.
    pub fn config_as<T: serde::de::DeserializeOwned>(&self) -> Result<T> {
        self.config
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| NnError::SavedConfig(e.to_string()))
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> NnError + '_ {
    move |source| NnError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` whole or not at all.
fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    subdiff_files::write(path, bytes).map_err(io(path))
}

/// Saves `tensors`, `config` and `origin` of a model of `kind` at `step` into the folder `dir`,
/// as trained at this process's [`KernelLevel`].
pub fn save(
    dir: &Path,
    kind: &str,
    step: u64,
    config: toml::Table,
    origin: Option<&Origin>,
    tensors: &[(String, Tensor)],
) -> Result<()> {
    let saved = Checkpoint {
        step,
        config,
        origin: origin.cloned(),
        kernels: Some(KernelLevel::detect()),
        tensors: BTreeMap::new(),
    };
    write_checkpoint(dir, kind, &saved, tensors)
}

/// Writes the header of `saved` (all but its tensors) and `tensors` into the folder `dir`.
fn write_checkpoint(
    dir: &Path,
    kind: &str,
    saved: &Checkpoint,
    tensors: &[(String, Tensor)],
) -> Result<()> {
    let step = saved.step;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let data = tensors
        .iter()
        .map(|(name, t)| {
            let values = t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()?;
            Ok((
                name.clone(),
                t.dims().to_vec(),
                values
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect::<Vec<u8>>(),
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    let views = data
        .iter()
        .map(|(name, shape, bytes)| {
            TensorView::new(Dtype::F32, shape.clone(), bytes).map(|v| (name.clone(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|err| problem(dir, format!("cannot lay out tensors: {err}")))?;
    let metadata = std::collections::HashMap::from([(STEP.to_string(), step.to_string())]);
    let bytes = safetensors::serialize(views, Some(metadata))
        .map_err(|err| problem(dir, err.to_string()))?;
    write(&dir.join(NEXT), &bytes)?;
    let mut header = toml::Table::new();
    header.insert("format_version".into(), CHECKPOINT_VERSION.into());
    header.insert("kind".into(), kind.into());
    header.insert("step".into(), (step as i64).into());
    if let Some(level) = saved.kernels {
        header.insert("kernels".into(), level.name().into());
    }
    header.insert("config".into(), toml::Value::Table(saved.config.clone()));
    if let Some(origin) = &saved.origin {
        header.insert("origin".into(), origin_table(origin));
    }
    write_header(dir, &header)?;
    let committed = dir.join(TENSORS);
    subdiff_files::rename(&dir.join(NEXT), &committed).map_err(io(&committed))
}

/// The step recorded in a tensors file's metadata (none in files saved before it was).
fn recorded_step(path: &Path, bytes: &[u8]) -> Result<Option<u64>> {
    let (_, metadata) = SafeTensors::read_metadata(bytes)
        .map_err(|err| problem(path, format!("not a safetensors file: {err}")))?;
    let Some(step) = metadata.metadata().as_ref().and_then(|m| m.get(STEP)) else {
        return Ok(None);
    };
    step.parse()
        .map(Some)
        .map_err(|_| problem(path, format!("metadata step `{step}` is not a step")))
}

/// The path and bytes of the tensors of the checkpoint in `dir` whose header is at `step`: the
/// committed file, or the next one if a save was stopped between its commit and its move.
fn read_tensors(dir: &Path, step: u64) -> Result<(PathBuf, Vec<u8>)> {
    let committed = dir.join(TENSORS);
    let bytes = std::fs::read(&committed).map_err(io(&committed))?;
    let recorded = recorded_step(&committed, &bytes)?;
    if recorded.is_none_or(|s| s == step) {
        return Ok((committed, bytes));
    }
    let next = dir.join(NEXT);
    if let Ok(next_bytes) = std::fs::read(&next)
        && recorded_step(&next, &next_bytes).ok().flatten() == Some(step)
    {
        return Ok((next, next_bytes));
    }
    Err(problem(
        &committed,
        format!(
            "holds the tensors of step {}, checkpoint.toml those of step {step}, and no {NEXT} \
             holds them: the folder was changed by hand, or by a save this build does not know",
            recorded.unwrap_or_default()
        ),
    ))
}

/// The header's step, a non-negative integer.
fn header_step(path: &Path, header: &toml::Table) -> Result<u64> {
    let step = header
        .get("step")
        .and_then(toml::Value::as_integer)
        .filter(|s| *s >= 0);
    Ok(step.ok_or_else(|| problem(path, "no valid `step`".into()))? as u64)
}

fn origin_table(origin: &Origin) -> toml::Value {
    toml::Value::try_from(origin).expect("origins serialise")
}

fn write_header(dir: &Path, header: &toml::Table) -> Result<()> {
    write(
        &dir.join("checkpoint.toml"),
        toml::to_string(header)
            .expect("tables serialise")
            .as_bytes(),
    )
}

/// Reads and checks `dir/checkpoint.toml`: its path and its table.
fn read_header(dir: &Path) -> Result<(PathBuf, toml::Table)> {
    let toml_path = dir.join("checkpoint.toml");
    let text = std::fs::read_to_string(&toml_path).map_err(io(&toml_path))?;
    let header: toml::Table =
        toml::from_str(&text).map_err(|err| problem(&toml_path, err.to_string()))?;
    let version = header
        .get("format_version")
        .and_then(toml::Value::as_integer);
    if version != Some(CHECKPOINT_VERSION) {
        return Err(problem(
            &toml_path,
            format!("format version {version:?}; this build reads {CHECKPOINT_VERSION}"),
        ));
    }
    Ok((toml_path, header))
}

fn parse_kernels(path: &Path, header: &toml::Table) -> Result<Option<KernelLevel>> {
    header
        .get("kernels")
        .map(|value| {
            value
                .as_str()
                .ok_or_else(|| "not a string".to_string())
                .and_then(str::parse)
                .map_err(|err| problem(path, format!("kernels: {err}")))
        })
        .transpose()
}

/// The kernel level the checkpoint in `dir` was trained at, if it records one.
pub fn trained_at(dir: &Path) -> Result<Option<KernelLevel>> {
    let (toml_path, header) = read_header(dir)?;
    parse_kernels(&toml_path, &header)
}

fn parse_origin(path: &Path, header: &toml::Table) -> Result<Option<Origin>> {
    header
        .get("origin")
        .map(|value| {
            value
                .clone()
                .try_into()
                .map_err(|err| problem(path, format!("origin: {err}")))
        })
        .transpose()
}

/// The origin recorded in the checkpoint in `dir`, if any (reads only its TOML).
pub fn origin(dir: &Path) -> Result<Option<Origin>> {
    let (path, header) = read_header(dir)?;
    parse_origin(&path, &header)
}

/// Records `origin` in the checkpoint in `dir` (a migration of checkpoints saved without
/// one); refuses to replace a different recorded origin.
pub fn set_origin(dir: &Path, origin: &Origin) -> Result<()> {
    let (path, mut header) = read_header(dir)?;
    if let Some(recorded) = parse_origin(&path, &header)? {
        if &recorded == origin {
            return Ok(());
        }
        return Err(problem(
            &path,
            format!("already records another origin: {recorded:?}"),
        ));
    }
    header.insert("origin".into(), origin_table(origin));
    write_header(dir, &header)
}

/// A SHA-256 fingerprint (hex) of the checkpoint in `dir`: of its header's and its tensors'
/// bytes, so any change to the weights or the config changes it.
pub fn content_hash(dir: &Path) -> Result<String> {
    let (toml_path, header) = read_header(dir)?;
    let toml_bytes = std::fs::read(&toml_path).map_err(io(&toml_path))?;
    let (_, tensor_bytes) = read_tensors(dir, header_step(&toml_path, &header)?)?;
    let mut hash = Sha256::new();
    for bytes in [toml_bytes, tensor_bytes] {
        hash.update((bytes.len() as u64).to_le_bytes());
        hash.update(&bytes);
    }
    Ok(format!("{:x}", hash.finalize()))
}

/// Loads the checkpoint in `dir`, checking its version and that it holds a model of `kind`.
pub fn load(dir: &Path, kind: &str, device: &Device) -> Result<Checkpoint> {
    let (toml_path, mut header) = read_header(dir)?;
    let found = header
        .get("kind")
        .and_then(toml::Value::as_str)
        .unwrap_or("");
    if found != kind {
        return Err(problem(
            &toml_path,
            format!("a `{found}` checkpoint, not `{kind}`"),
        ));
    }
    let step = header_step(&toml_path, &header)?;
    let origin = parse_origin(&toml_path, &header)?;
    let kernels = parse_kernels(&toml_path, &header)?;
    let Some(toml::Value::Table(config)) = header.remove("config") else {
        return Err(problem(&toml_path, "no `[config]` table".into()));
    };
    let (tensor_path, bytes) = read_tensors(dir, step)?;
    let file = SafeTensors::deserialize(&bytes)
        .map_err(|err| problem(&tensor_path, format!("not a safetensors file: {err}")))?;
    let mut tensors = BTreeMap::new();
    for (name, view) in file.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(problem(
                &tensor_path,
                format!("tensor `{name}` is {:?}, expected F32", view.dtype()),
            ));
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(problem(
                &tensor_path,
                format!("tensor `{name}` holds a non-finite value at {i}"),
            ));
        }
        tensors.insert(name, Tensor::from_vec(values, view.shape(), device)?);
    }
    Ok(Checkpoint {
        step,
        config,
        origin,
        kernels,
        tensors,
    })
}

/// Copies the checkpoint of `kind` in `from` to `to` with only the tensors whose names `keep`
/// accepts (an inference export: weights without optimiser moments), the same step, config,
/// origin and kernel level.
pub fn export(from: &Path, to: &Path, kind: &str, keep: impl Fn(&str) -> bool) -> Result<()> {
    let mut saved = load(from, kind, &Device::Cpu)?;
    let kept: Vec<(String, Tensor)> = std::mem::take(&mut saved.tensors)
        .into_iter()
        .filter(|(name, _)| keep(name))
        .collect();
    write_checkpoint(to, kind, &saved, &kept)
}

fn problem(path: &Path, problem: String) -> NnError {
    NnError::Checkpoint {
        path: PathBuf::from(path),
        problem,
    }
}
