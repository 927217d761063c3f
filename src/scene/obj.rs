//! OBJ meshes via tobj (stub; being written).
use super::{SceneError, TriangleMesh};
use std::path::Path;

pub fn load(path: &Path) -> Result<TriangleMesh, SceneError> {
    Err(SceneError::Mesh { path: path.display().to_string(), message: "OBJ loader not yet written".into() })
}
