//! OBJ meshes via `tobj` (triangulated, one index per vertex), all models merged into one mesh.
//! Materials (`mtllib`) are ignored; `.obj.gz` is read transparently.
use super::{SceneError, TriangleMesh};
use glam::Vec3;
use std::path::Path;

/// Loads an OBJ file as one object-space mesh; normals are kept only if every model has them.
pub fn load(path: &Path) -> Result<TriangleMesh, SceneError> {
    let bytes = super::ply::read_file_bytes(path)?;
    let mesh_err = |message: String| SceneError::Mesh { path: path.display().to_string(), message };
    let (models, _) = tobj::load_obj_buf(&mut &bytes[..], &tobj::GPU_LOAD_OPTIONS, |_| Ok(Default::default()))
        .map_err(|e| mesh_err(format!("OBJ: {e}")))?;
    let mut mesh = TriangleMesh::default();
    let mut normals = Vec::new();
    let mut all_normals = true;
    for m in &models {
        let m = &m.mesh;
        let base = mesh.positions.len() as u32;
        let nv = m.positions.len() / 3;
        mesh.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        if m.normals.len() == m.positions.len() {
            normals.extend(m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2])));
        } else {
            all_normals = false;
        }
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= nv) {
                return Err(mesh_err(format!("vertex index out of range (0..{nv})")));
            }
            mesh.indices.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) {
        return Err(mesh_err("non-finite vertex position".into()));
    }
    if all_normals && !normals.is_empty() {
        mesh.normals = Some(normals);
    }
    Ok(mesh)
}
