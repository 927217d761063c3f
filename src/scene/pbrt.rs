//! pbrt-v2/v3/v4 scene file subset (stub; being written).
use super::{SceneDescription, SceneError};
use std::path::Path;

pub fn load(path: &Path) -> Result<SceneDescription, SceneError> {
    Err(SceneError::Syntax { location: path.display().to_string(), message: "pbrt loader not yet written".into() })
}
