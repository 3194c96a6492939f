//! `Scene`: the union of primitives, whose signed distance is the minimum of theirs.
//! Serialisable as TOML:
//!
//! ```toml
//! [[shapes]]
//! kind = "plane"
//! normal = [0.0, 0.0, 1.0]
//! offset = 0.0
//!
//! [[shapes]]
//! kind = "box"
//! half_extents = [0.1, 0.2, 0.05]
//! pose = { position = [0.5, 0.0, 0.05], orientation = [1.0, 0.0, 0.0, 0.0] }
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::SignedDistance;
use crate::error::{Result, SdfError};
use crate::shape::Shape;

/// A union of validated shapes. An empty scene is everywhere at infinite distance.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Scene {
    shapes: Vec<Shape>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(default)]
    shapes: Vec<Shape>,
}

impl Scene {
    /// The union of `shapes`, checked (positive sizes, non-zero normals and quaternions) and
    /// normalised.
    pub fn new(shapes: Vec<Shape>) -> Result<Self> {
        let shapes = shapes
            .iter()
            .enumerate()
            .map(|(i, shape)| shape.validated(i))
            .collect::<Result<_>>()?;
        Ok(Self { shapes })
    }

    /// The shapes, normalised.
    pub fn shapes(&self) -> &[Shape] {
        &self.shapes
    }

    /// Parses a scene from TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self> {
        let file: SceneFile = toml::from_str(text).map_err(|err| SdfError::Parse {
            path: origin.to_path_buf(),
            message: err.to_string(),
        })?;
        Self::new(file.shapes).map_err(|err| SdfError::Parse {
            path: origin.to_path_buf(),
            message: err.to_string(),
        })
    }

    /// Reads a scene from a TOML file.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SdfError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// The scene as TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("scenes of finite numbers always serialise")
    }
}

impl SignedDistance for Scene {
    fn distance(&self, point: [f64; 3]) -> f64 {
        self.shapes
            .iter()
            .map(|shape| shape.distance(point))
            .fold(f64::INFINITY, f64::min)
    }
}

impl SignedDistance for Shape {
    fn distance(&self, point: [f64; 3]) -> f64 {
        Shape::distance(self, point)
    }
}
