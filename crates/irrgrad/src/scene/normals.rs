//! Vertex normals for meshes that have none, computed at load.
//!
//! Scans and generated terrains come without normals; shaded with face normals they look
//! faceted, and the irradiance cache's normal test (`docs/irradiance-caching.md` §3.1) then
//! refuses neighbouring records across every facet. Each vertex gets the **angle-weighted**
//! mean of its faces' normals (Thürmer & Wüthrich 1998, *Computing vertex normals from
//! polygonal facets*, JGT 3(1)): a face counts with the angle it subtends at the vertex, which,
//! unlike area or plain averaging, does not depend on how a surface happens to be triangulated.
//!
//! **Creases.** Faces around a vertex are joined into smoothing groups across the edges they
//! share with the vertex, but only where the two faces meet at no more than the crease angle.
//! Each group gets its own normal; every group but the first becomes a new vertex (same
//! position), so the edge stays sharp. A cube at any crease angle below 90° keeps its face
//! normals exactly.
//!
//! **Flat meshes stay normal-less.** When every corner's computed normal equals its face normal
//! (boxes, quads, anything whose creases split all edges), the mesh is left as it was, so the
//! images of flat scenes stay bit-identical and no memory is spent.
use super::TriangleMesh;
use glam::Vec3;
use rayon::prelude::*;

/// How a mesh without normals is shaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum NormalMode {
    /// Angle-weighted vertex normals with creases (the default).
    #[default]
    Smooth,
    /// Face normals (the mesh is left as loaded).
    Face,
}

impl NormalMode {
    pub const NAMES: [&'static str; 2] = ["smooth", "face"];

    pub fn from_name(name: &str) -> Option<NormalMode> {
        match name {
            "smooth" => Some(NormalMode::Smooth),
            "face" => Some(NormalMode::Face),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            NormalMode::Smooth => "smooth",
            NormalMode::Face => "face",
        }
    }
}

/// Default crease angle in degrees: faces meeting at more than this keep their edge.
pub const DEFAULT_CREASE_DEGREES: f32 = 60.0;

/// What the loaders do for meshes without normals (`--normals`, `--crease-angle`, and per shape
/// pbrt's `"bool facenormals"` / `"float creaseangle"`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NormalOptions {
    pub mode: NormalMode,
    /// Largest angle, in degrees, between two faces that are still smoothed across their edge.
    pub crease_degrees: f32,
}

impl Default for NormalOptions {
    fn default() -> Self {
        NormalOptions { mode: NormalMode::Smooth, crease_degrees: DEFAULT_CREASE_DEGREES }
    }
}

impl NormalOptions {
    /// Refuses a crease angle outside [0, 180] degrees (or NaN).
    pub fn check(&self) -> Result<(), String> {
        if !(0.0..=180.0).contains(&self.crease_degrees) {
            return Err(format!("crease angle {} must be between 0 and 180 degrees", self.crease_degrees));
        }
        Ok(())
    }
}

/// Gives `mesh` computed vertex normals when it has none and `opts` asks for smooth ones.
/// Returns whether normals were attached (false for meshes with normals, face mode, and flat
/// meshes, which are left untouched). Called once per loaded mesh (PLY, OBJ, pbrt
/// `trianglemesh`/`plymesh`), from `scene::load` and the pbrt shape builder.
pub fn complete(mesh: &mut TriangleMesh, opts: &NormalOptions) -> bool {
    if mesh.normals.is_some() || opts.mode == NormalMode::Face || mesh.indices.is_empty() {
        return false;
    }
    let Some(s) = smooth(mesh, opts.crease_degrees) else { return false };
    if !s.sources.is_empty() {
        mesh.positions.reserve_exact(s.sources.len());
        for &v in &s.sources {
            let p = mesh.positions[v as usize];
            mesh.positions.push(p);
        }
        for &(corner, vertex) in &s.remap {
            mesh.indices[(corner / 3) as usize][(corner % 3) as usize] = vertex;
        }
    }
    mesh.normals = Some(s.normals);
    true
}

/// Smoothed normals of a mesh: one per vertex, then one per split vertex.
#[derive(Debug)]
pub struct Smoothed {
    /// Unit normals (zero where every face around the vertex is degenerate): the mesh's
    /// vertices first, then the new vertices in `sources` order.
    pub normals: Vec<Vec3>,
    /// For each new vertex (a smoothing group beyond a vertex's first), the vertex it copies.
    pub sources: Vec<u32>,
    /// Corners (`3·face + k`) that move to a new vertex, with that vertex's index.
    pub remap: Vec<(u32, u32)>,
}

/// The oriented unit normal of a face (zero if degenerate), as `world.rs` orients it.
fn face_normal(p: [Vec3; 3], flip: bool) -> Vec3 {
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
    if flip {
        -n
    } else {
        n
    }
}

/// The angle of a triangle at corner `k` (robust form: atan2 of |e1 × e2| and e1 · e2).
fn corner_angle(p: [Vec3; 3], k: usize) -> f32 {
    let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
    let (e1, e2) = (b - a, c - a);
    e1.cross(e2).length().atan2(e1.dot(e2))
}

/// Vertices per parallel task.
const CHUNK: usize = 1 << 14;

/// A smoothing group beyond a vertex's first, which becomes a new vertex.
struct Split {
    /// The vertex it splits from.
    vertex: u32,
    /// The group's normal.
    normal: Vec3,
    /// The corners (3 · face + corner) that move to the new vertex.
    corners: Vec<u32>,
}

/// Smallest `1 − cos` at which a computed normal still counts as its face's normal.
const FLAT_TOLERANCE: f32 = 2e-7;

/// Angle-weighted vertex normals of `mesh` with creases above `crease_degrees` kept (see the
/// module doc), or `None` when every corner would get its own face's normal (a flat mesh).
pub fn smooth(mesh: &TriangleMesh, crease_degrees: f32) -> Option<Smoothed> {
    let (nv, flip) = (mesh.positions.len(), mesh.flip_orientation);
    let cos_crease = crease_degrees.to_radians().cos();
    // Corners around each vertex (counting sort: `start[v]..start[v + 1]` in `corners`).
    let mut start = vec![0u32; nv + 1];
    for t in &mesh.indices {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut corners = vec![0u32; mesh.indices.len() * 3];
    {
        let mut fill = start.clone();
        for (f, t) in mesh.indices.iter().enumerate() {
            for (k, &v) in t.iter().enumerate() {
                corners[fill[v as usize] as usize] = (3 * f + k) as u32;
                fill[v as usize] += 1;
            }
        }
    }
    // Vertices in parallel chunks; the new vertices are numbered afterwards in vertex order, so
    // the result does not depend on the thread count.
    let mut normals = vec![Vec3::ZERO; nv];
    let parts: Vec<(bool, Vec<Split>)> = normals
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(chunk, out)| {
            let mut flat = true;
            let mut splits = Vec::new();
            // Per-vertex scratch, reused.
            let (mut fnorm, mut weight, mut parent, mut edges) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            // `group_of_root[r]`: the group of union-find root `r` (roots index `around`), so
            // that a vertex shared by a million faces costs linear time, not quadratic.
            let (mut group_of, mut sums, mut group_of_root): (Vec<usize>, Vec<Vec3>, Vec<usize>) =
                (Vec::new(), Vec::new(), Vec::new());
            let mut moved: Vec<(usize, u32)> = Vec::new();
            for (j, slot) in out.iter_mut().enumerate() {
                let v = chunk * CHUNK + j;
                let around = &corners[start[v] as usize..start[v + 1] as usize];
                if around.is_empty() {
                    continue;
                }
                fnorm.clear();
                weight.clear();
                edges.clear();
                for (i, &c) in around.iter().enumerate() {
                    let (f, k) = ((c / 3) as usize, (c % 3) as usize);
                    let t = mesh.indices[f];
                    let p = t.map(|i| mesh.positions[i as usize]);
                    let n = face_normal(p, flip);
                    fnorm.push(n);
                    weight.push(if n == Vec3::ZERO { 0.0 } else { corner_angle(p, k) });
                    // The two edges this face has at v, named by their other vertex.
                    for w in [t[(k + 1) % 3], t[(k + 2) % 3]] {
                        if w as usize != v {
                            edges.push((w, i as u32));
                        }
                    }
                }
                // Union faces that share an edge at v and meet within the crease angle.
                parent.clear();
                parent.extend(0..around.len() as u32);
                edges.sort_unstable();
                for pair in edges.windows(2) {
                    let ((w0, a), (w1, b)) = (pair[0], pair[1]);
                    if w0 == w1 && fnorm[a as usize].dot(fnorm[b as usize]) >= cos_crease {
                        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                        // The smaller root wins, so groups are numbered by their first face.
                        parent[ra.max(rb) as usize] = ra.min(rb);
                    }
                }
                // Groups numbered by their first face; degenerate faces (never hit) join group 0 so
                // that they cannot split a vertex.
                group_of.clear();
                group_of.resize(around.len(), usize::MAX);
                sums.clear();
                group_of_root.clear();
                group_of_root.resize(around.len(), usize::MAX);
                for i in 0..around.len() {
                    if fnorm[i] == Vec3::ZERO {
                        continue;
                    }
                    let r = find(&mut parent, i as u32) as usize;
                    if group_of_root[r] == usize::MAX {
                        group_of_root[r] = sums.len();
                        sums.push(Vec3::ZERO);
                    }
                    let g = group_of_root[r];
                    group_of[i] = g;
                    sums[g] += fnorm[i] * weight[i];
                }
                if sums.is_empty() {
                    sums.push(Vec3::ZERO);
                }
                for g in group_of.iter_mut().filter(|g| **g == usize::MAX) {
                    *g = 0;
                }
                let group_normals: Vec<Vec3> = sums.iter().map(|s| s.normalize_or_zero()).collect();
                for (i, &g) in group_of.iter().enumerate() {
                    if fnorm[i] != Vec3::ZERO && 1.0 - group_normals[g].dot(fnorm[i]) > FLAT_TOLERANCE {
                        flat = false;
                    }
                }
                *slot = group_normals[0];
                if group_normals.len() > 1 {
                    // The corners of each group beyond the first, in `around` order (a stable sort
                    // by group rather than one scan of `around` per group).
                    moved.clear();
                    moved.extend(around.iter().zip(&group_of).filter(|(_, &g)| g > 0).map(|(&c, &g)| (g, c)));
                    moved.sort_by_key(|&(g, _)| g);
                    for run in moved.chunk_by(|a, b| a.0 == b.0) {
                        let corners = run.iter().map(|&(_, c)| c).collect();
                        splits.push(Split { vertex: v as u32, normal: group_normals[run[0].0], corners });
                    }
                }
            }
            (flat, splits)
        })
        .collect();
    let flat = parts.iter().all(|(f, _)| *f);
    let (mut sources, mut remap) = (Vec::new(), Vec::new());
    for Split { vertex, normal, corners } in parts.into_iter().flat_map(|(_, s)| s) {
        let new = (nv + sources.len()) as u32;
        sources.push(vertex);
        normals.push(normal);
        remap.extend(corners.into_iter().map(|c| (c, new)));
    }
    if flat {
        return None;
    }
    Some(Smoothed { normals, sources, remap })
}

/// Union–find root with path halving.
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let up = parent[parent[i as usize] as usize];
        parent[i as usize] = up;
        i = up;
    }
    i
}
