//! OBJ meshes via `tobj` (triangulated, one index per vertex), all models merged into one mesh.
//! Materials (`mtllib`) are ignored (a missing one is warned about); `.obj.gz` is read
//! transparently.
use super::{SceneError, TriangleMesh};
use glam::{Vec2, Vec3};
use std::path::Path;

/// Loads an OBJ file as one object-space mesh; normals and `vt` texture coordinates are kept
/// only if every model has them.
pub fn load(path: &Path) -> Result<TriangleMesh, SceneError> {
    load_with_warnings(path).map(|(mesh, _)| mesh)
}

/// Loads an OBJ file and the warnings about it, each naming the file.
pub fn load_with_warnings(path: &Path) -> Result<(TriangleMesh, Vec<String>), SceneError> {
    let bytes = super::read_input(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let (mesh, notes) = parse_with_warnings(&bytes, Some(dir)).map_err(|e| match e.line {
        Some(line) => SceneError::Syntax { location: format!("{}:{line}", path.display()), message: e.message },
        None => SceneError::Mesh { path: path.display().to_string(), message: e.message },
    })?;
    Ok((mesh, notes.into_iter().map(|n| format!("{}: {n}", path.display())).collect()))
}

/// Why OBJ text cannot be read, with the (1-based) line to blame where one is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjError {
    pub line: Option<usize>,
    pub message: String,
}

impl std::fmt::Display for ObjError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl From<String> for ObjError {
    fn from(message: String) -> ObjError {
        ObjError { line: None, message }
    }
}

/// Parses OBJ text held in memory (the fuzzing entry point); touches no files.
pub fn parse(bytes: &[u8]) -> Result<TriangleMesh, String> {
    parse_with_warnings(bytes, None).map(|(mesh, _)| mesh).map_err(|e| e.to_string())
}

/// Parses OBJ text; `mtllib` names are checked for existence against `dir` when given.
pub fn parse_with_warnings(bytes: &[u8], dir: Option<&Path>) -> Result<(TriangleMesh, Vec<String>), ObjError> {
    let notes = std::cell::RefCell::new(Vec::new());
    let (models, _) = tobj::load_obj_buf(&mut &bytes[..], &tobj::GPU_LOAD_OPTIONS, |lib| {
        if let Some(dir) = dir {
            if !dir.join(lib).is_file() {
                notes.borrow_mut().push(format!(
                    "mtllib \"{}\" not found (materials are not read anyway; every face is matte)",
                    super::clip(lib.to_string_lossy().as_bytes())
                ));
            }
        }
        Ok(Default::default())
    })
    .map_err(|e| match (&e, face_index_line(bytes)) {
        (tobj::LoadError::FaceVertexOutOfBounds, Some((line, text))) => {
            ObjError { line: Some(line), message: format!("OBJ: {e} \"{text}\"") }
        }
        _ => ObjError::from(format!("OBJ: {e}")),
    })?;
    let mut notes = notes.into_inner();
    let short = bytes
        .split(|&b| b == b'\n')
        .filter(|l| l.starts_with(b"f ") || l.starts_with(b"f\t"))
        .filter(|l| l.split(|b| b.is_ascii_whitespace()).filter(|w| !w.is_empty()).count() < 4)
        .count();
    if short > 0 {
        notes.push(format!("{short} faces with fewer than 3 vertices dropped"));
    }
    let mut mesh = TriangleMesh::default();
    let mut normals = Vec::new();
    let mut all_normals = true;
    let mut uvs = Vec::new();
    let mut all_uvs = true;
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
        // `vt` coordinates, one pair per vertex (tobj's single-index layout).
        if m.texcoords.len() == nv * 2 {
            uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        } else {
            all_uvs = false;
        }
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= nv) {
                return Err(format!("vertex index out of range (0..{nv})").into());
            }
            mesh.indices.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    if mesh.positions.iter().any(|p| !p.is_finite()) {
        return Err(match non_finite_vertex_line(bytes) {
            Some((line, text)) => {
                ObjError { line: Some(line), message: format!("non-finite vertex position \"{text}\"") }
            }
            None => ObjError::from("non-finite vertex position".to_string()),
        });
    }
    if all_normals && !normals.is_empty() {
        mesh.normals = Some(normals);
    }
    if all_uvs && !uvs.is_empty() && uvs.iter().all(|t| t.is_finite()) {
        mesh.uvs = Some(uvs);
    }
    Ok((mesh, notes))
}

/// The first `f` statement (1-based line, its text clipped) with a position index outside the
/// file's vertices (1-based; a negative index counts back from the last vertex before it).
fn face_index_line(bytes: &[u8]) -> Option<(usize, String)> {
    let lines: Vec<_> = bytes.split(|&b| b == b'\n').map(String::from_utf8_lossy).collect();
    let total = lines.iter().filter(|t| t.split_ascii_whitespace().next() == Some("v")).count() as i64;
    let mut before = 0i64;
    lines.iter().enumerate().find_map(|(i, text)| {
        let mut words = text.split_ascii_whitespace();
        match words.next() {
            Some("v") => before += 1,
            Some("f") => {
                let outside = words.filter_map(|w| w.split('/').next()?.parse::<i64>().ok()).any(|k| {
                    if k < 0 {
                        before.checked_add(k).is_none_or(|first| first < 0)
                    } else {
                        !(1..=total).contains(&k)
                    }
                });
                if outside {
                    return Some((i + 1, super::clip(text.trim().as_bytes())));
                }
            }
            _ => {}
        }
        None
    })
}

/// The first `v` statement (1-based line, its text clipped) with a coordinate that is not a
/// finite `f32`, as tobj reads it (a NaN, an infinity, or a number past `f32::MAX`).
fn non_finite_vertex_line(bytes: &[u8]) -> Option<(usize, String)> {
    bytes.split(|&b| b == b'\n').enumerate().find_map(|(i, line)| {
        let text = String::from_utf8_lossy(line);
        let mut words = text.split_ascii_whitespace();
        let bad = words.next() == Some("v") && words.take(3).any(|w| w.parse::<f32>().is_ok_and(|x| !x.is_finite()));
        bad.then(|| (i + 1, super::clip(text.trim().as_bytes())))
    })
}
