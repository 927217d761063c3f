//! pbrt's `loopsubdiv` shape: Loop subdivision of a triangle mesh (C. Loop, *Smooth Subdivision
//! Surfaces Based on Triangles*, 1987), `levels` times, then every vertex moved to its limit
//! position and given the limit surface's normal (`docs/pbrt-format.md`, "Loop subdivision").
//!
//! Each level splits every triangle into four. A vertex of the coarser mesh (even) moves to
//! (1 − nβ)·v + β·Σ neighbours, β = 3/16 for n = 3 and 3/(8n) otherwise (Warren's weights, as
//! pbrt uses); on a boundary, to ¾·v + ⅛·(the two boundary neighbours). A new vertex on an
//! edge (odd) is ⅜·(its ends) + ⅛·(the two opposite vertices), or the edge's midpoint on a
//! boundary. After the last level a vertex goes to its limit, (1 − nχ)·v + χ·Σ neighbours with
//! χ = 1/(n + 3/(8β)), or ⅔·v + ⅙·(boundary neighbours) (the limit of the cubic B-spline the
//! boundary rule is; pbrt weighs them ⅕), and its normal is the cross product of the limit
//! tangents (Hoppe et al., *Piecewise Smooth Surface Reconstruction*, 1994), turned to the
//! side the triangles' winding faces. (On a boundary vertex of more than three triangles,
//! Hoppe et al.'s mask across the boundary belongs to their modified rules; with Loop's plain
//! boundary rules, which pbrt uses too, it is off by a few degrees after one level and halves
//! that each level.)
//!
//! The rules need a manifold control mesh: every edge in one or two triangles, wound
//! consistently, and around every vertex one fan of triangles. Other meshes are refused
//! ([`SubdivisionError::NotManifold`]); the caller renders them unsubdivided.
use super::TriangleMesh;
use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// The most triangles a subdivided mesh may have: 4^levels times the control mesh's.
pub const MAX_TRIANGLES: u64 = 1 << 24;

/// Why a mesh was not subdivided.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SubdivisionError {
    #[error("{control} triangles at {levels} levels would make more than {max} triangles")]
    TooLarge { control: usize, levels: u32, max: u64 },
    #[error("the control mesh is not a consistently wound manifold ({0})")]
    NotManifold(&'static str),
}

/// One undirected edge: its two ends and the vertex opposite it in each of its triangles
/// (`opposite[1]` is [`NONE`] on a boundary).
#[derive(Clone, Copy, Debug)]
struct Edge {
    ends: [u32; 2],
    opposite: [u32; 2],
}

impl Edge {
    fn is_boundary(&self) -> bool {
        self.opposite[1] == NONE
    }
}

/// No vertex.
const NONE: u32 = u32::MAX;

/// The edges of a triangle mesh, and for each triangle the edge of each corner (corner k's
/// edge runs from corner k to corner k + 1).
struct Edges {
    edges: Vec<Edge>,
    of_triangle: Vec<[u32; 3]>,
}

impl Edges {
    fn of(indices: &[[u32; 3]]) -> Result<Edges, SubdivisionError> {
        // Every directed edge, keyed by its ends in increasing order; equal keys come together.
        let mut directed: Vec<(u64, u32)> = Vec::with_capacity(3 * indices.len());
        for (t, tri) in indices.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                directed.push(((a.min(b) as u64) << 32 | a.max(b) as u64, (3 * t + k) as u32));
            }
        }
        directed.sort_unstable();
        let mut edges = Vec::with_capacity(directed.len() / 2 + 1);
        let mut of_triangle = vec![[0u32; 3]; indices.len()];
        let corner = |c: u32| {
            let (t, k) = (c as usize / 3, c as usize % 3);
            let tri = indices[t];
            (t, k, [tri[k], tri[(k + 1) % 3]], tri[(k + 2) % 3])
        };
        for group in directed.chunk_by(|a, b| a.0 == b.0) {
            let e = edges.len() as u32;
            let (t0, k0, ends, opposite0) = corner(group[0].1);
            of_triangle[t0][k0] = e;
            let opposite1 = match group {
                [_] => NONE,
                [_, second] => {
                    let (t1, k1, ends1, opposite1) = corner(second.1);
                    if ends1 == ends {
                        return Err(SubdivisionError::NotManifold("two triangles wound the same way across an edge"));
                    }
                    of_triangle[t1][k1] = e;
                    opposite1
                }
                _ => return Err(SubdivisionError::NotManifold("an edge in more than two triangles")),
            };
            edges.push(Edge { ends, opposite: [opposite0, opposite1] });
        }
        Ok(Edges { edges, of_triangle })
    }
}

/// What Loop's vertex rules read of each vertex: its valence, the sum of its neighbours and,
/// on a boundary, its two boundary neighbours.
#[derive(Clone, Copy, Debug, Default)]
struct Star {
    valence: u32,
    neighbour_sum: Vec3,
    boundary: [u32; 2],
    boundary_count: u32,
}

fn stars(positions: &[Vec3], edges: &[Edge]) -> Result<Vec<Star>, SubdivisionError> {
    let mut stars = vec![Star::default(); positions.len()];
    for edge in edges {
        for (v, other) in [(edge.ends[0], edge.ends[1]), (edge.ends[1], edge.ends[0])] {
            let star = &mut stars[v as usize];
            star.valence += 1;
            star.neighbour_sum += positions[other as usize];
            if edge.is_boundary() {
                if star.boundary_count == 2 {
                    return Err(SubdivisionError::NotManifold("a vertex where boundaries meet"));
                }
                star.boundary[star.boundary_count as usize] = other;
                star.boundary_count += 1;
            }
        }
    }
    Ok(stars)
}

impl Star {
    /// Loop's mask of a vertex at `v`: inside the mesh (1 − n·w)·v + w·Σ neighbours with
    /// w = `interior(n)`; on a boundary (1 − 2b)·v + b·(its two boundary neighbours); a vertex
    /// of no triangle stays where it is. The even rule and the limit rule are both this shape.
    fn mask(&self, v: Vec3, positions: &[Vec3], boundary: f32, interior: impl Fn(u32) -> f32) -> Vec3 {
        match (self.valence, self.boundary_count) {
            (0, _) => v,
            (_, 2) => {
                let [a, b] = self.boundary.map(|i| positions[i as usize]);
                (1.0 - 2.0 * boundary) * v + boundary * (a + b)
            }
            (n, _) => (1.0 - n as f32 * interior(n)) * v + interior(n) * self.neighbour_sum,
        }
    }
}

/// Warren's β for an interior vertex of valence `n`.
fn beta(n: u32) -> f32 {
    if n == 3 {
        3.0 / 16.0
    } else {
        3.0 / (8.0 * n as f32)
    }
}

/// χ of the limit mask of an interior vertex of valence `n`: 1 / (n + 3/(8β)).
fn chi(n: u32) -> f32 {
    1.0 / (n as f32 + 3.0 / (8.0 * beta(n)))
}

/// A mesh with its edges and its vertices' stars, what Loop's rules read.
struct Level {
    positions: Vec<Vec3>,
    indices: Vec<[u32; 3]>,
    edges: Edges,
    stars: Vec<Star>,
}

impl Level {
    fn of(positions: Vec<Vec3>, indices: Vec<[u32; 3]>) -> Result<Level, SubdivisionError> {
        let edges = Edges::of(&indices)?;
        let stars = stars(&positions, &edges.edges)?;
        Ok(Level { positions, indices, edges, stars })
    }
}

/// One level: every triangle split in four, the even vertices moved, the odd ones added after
/// them (vertex count + edge index).
fn refine(level: &Level) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let Level { positions, indices, edges: Edges { edges, of_triangle }, stars } = level;
    let mut next: Vec<Vec3> = positions.iter().zip(stars).map(|(&v, s)| s.mask(v, positions, 0.125, beta)).collect();
    next.extend(edges.iter().map(|e| {
        let [a, b] = e.ends.map(|i| positions[i as usize]);
        if e.is_boundary() {
            0.5 * (a + b)
        } else {
            let [c, d] = e.opposite.map(|i| positions[i as usize]);
            0.375 * (a + b) + 0.125 * (c + d)
        }
    }));
    let odd = positions.len() as u32;
    let mut refined = Vec::with_capacity(4 * indices.len());
    for (tri, e) in indices.iter().zip(of_triangle) {
        let [m01, m12, m20] = e.map(|e| odd + e);
        refined.extend([[tri[0], m01, m20], [tri[1], m12, m01], [tri[2], m20, m12], [m01, m12, m20]]);
    }
    (next, refined)
}

/// Each vertex's neighbours in order around it (the order the triangles' winding turns; on a
/// boundary from the neighbour whose edge starts a triangle to the one whose edge ends one),
/// in one list with offsets per vertex. `Err` where a vertex's triangles form more than one fan.
struct Rings {
    offsets: Vec<u32>,
    ring: Vec<u32>,
}

impl Rings {
    fn of(vertex_count: usize, indices: &[[u32; 3]], stars: &[Star]) -> Result<Rings, SubdivisionError> {
        // The triangles around each vertex as (next corner, the one after it).
        let mut offsets = vec![0u32; vertex_count + 1];
        for &v in indices.iter().flatten() {
            offsets[v as usize + 1] += 1;
        }
        for v in 0..vertex_count {
            offsets[v + 1] += offsets[v];
        }
        let mut fill = offsets.clone();
        let mut fan = vec![[0u32; 2]; 3 * indices.len()];
        for tri in indices {
            for k in 0..3 {
                let v = tri[k] as usize;
                fan[fill[v] as usize] = [tri[(k + 1) % 3], tri[(k + 2) % 3]];
                fill[v] += 1;
            }
        }
        let mut ring_offsets = Vec::with_capacity(vertex_count + 1);
        let mut ring = Vec::with_capacity(fan.len() + vertex_count);
        ring_offsets.push(0);
        for (v, star) in stars.iter().enumerate() {
            let around = &fan[offsets[v] as usize..offsets[v + 1] as usize];
            if let Some(&[first, _]) = around.first() {
                // A boundary ring starts at the neighbour no triangle's pair ends with.
                let start = match star.boundary_count {
                    2 => *star.boundary.iter().find(|&&b| around.iter().all(|p| p[1] != b)).unwrap_or(&first),
                    _ => first,
                };
                let begin = ring.len();
                let mut at = start;
                loop {
                    ring.push(at);
                    let Some(&[_, then]) = around.iter().find(|p| p[0] == at) else { break };
                    if then == start || ring.len() - begin > around.len() {
                        break;
                    }
                    at = then;
                }
                if ring.len() - begin != star.valence as usize {
                    return Err(SubdivisionError::NotManifold("a vertex whose triangles form more than one fan"));
                }
            }
            ring_offsets.push(ring.len() as u32);
        }
        Ok(Rings { offsets: ring_offsets, ring })
    }

    fn around(&self, v: usize) -> &[u32] {
        &self.ring[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }
}

/// The limit surface's normal at a vertex from its ordered ring (Hoppe et al. 1994), on
/// the side `facing` (the sum of its triangles' normals) points to.
fn limit_normal(v: Vec3, ring: &[Vec3], boundary: bool, facing: Vec3) -> Vec3 {
    let n = ring.len();
    let (along, across) = if !boundary {
        let (mut s, mut t) = (Vec3::ZERO, Vec3::ZERO);
        for (i, &p) in ring.iter().enumerate() {
            let angle = TAU * i as f32 / n as f32;
            s += angle.cos() * p;
            t += angle.sin() * p;
        }
        (s, t)
    } else {
        let along = ring[n - 1] - ring[0];
        let across = match n {
            2 => ring[0] + ring[1] - 2.0 * v,
            3 => ring[1] - v,
            4 => -ring[0] + 2.0 * ring[1] + 2.0 * ring[2] - ring[3] - 2.0 * v,
            _ => {
                let theta = PI / (n - 1) as f32;
                let inner: Vec3 =
                    (1..n - 1).map(|i| (2.0 * theta.cos() - 2.0) * (i as f32 * theta).sin() * ring[i]).sum();
                theta.sin() * (ring[0] + ring[n - 1]) + inner
            }
        };
        (along, across)
    };
    let normal = along.cross(across).normalize_or_zero();
    match normal.dot(facing) {
        d if d > 0.0 => normal,
        d if d < 0.0 => -normal,
        _ => facing.normalize_or(Vec3::Z),
    }
}

/// `mesh` subdivided `levels` times by Loop's rules, its vertices at their limit positions with
/// the limit normals (module doc), into at most `max_triangles` triangles ([`MAX_TRIANGLES`]
/// for scenes). Triangles that repeat a vertex are dropped first; the file's normals and
/// texture coordinates are not carried through (as in pbrt).
pub fn loop_subdivide(mesh: &TriangleMesh, levels: u32, max_triangles: u64) -> Result<TriangleMesh, SubdivisionError> {
    let indices: Vec<[u32; 3]> =
        mesh.indices.iter().copied().filter(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0]).collect();
    // 4^20 > 2^24 ≥ max: past 20 levels any triangle is too many, and below it the product fits.
    let max = max_triangles.min(MAX_TRIANGLES);
    if !indices.is_empty() && (levels > 20 || indices.len() as u128 * 4u128.pow(levels) > max as u128) {
        return Err(SubdivisionError::TooLarge { control: indices.len(), levels, max });
    }
    // The control mesh's fans are checked once: refinement keeps a manifold a manifold.
    let mut level = Level::of(mesh.positions.clone(), indices)?;
    let mut rings = Rings::of(level.positions.len(), &level.indices, &level.stars)?;
    for _ in 0..levels {
        let (positions, indices) = refine(&level);
        level = Level::of(positions, indices)?;
    }
    if levels > 0 {
        rings = Rings::of(level.positions.len(), &level.indices, &level.stars)?;
    }
    let Level { positions, indices, stars, .. } = level;
    let mut facing = vec![Vec3::ZERO; positions.len()];
    for t in &indices {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        t.iter().for_each(|&i| facing[i as usize] += n);
    }
    let mut ring = Vec::new();
    let normals = (0..positions.len())
        .map(|v| {
            ring.clear();
            ring.extend(rings.around(v).iter().map(|&i| positions[i as usize]));
            match ring.len() {
                0 => facing[v].normalize_or(Vec3::Z),
                _ => limit_normal(positions[v], &ring, stars[v].boundary_count == 2, facing[v]),
            }
        })
        .collect();
    let limit = positions.iter().zip(&stars).map(|(&v, s)| s.mask(v, &positions, 1.0 / 6.0, chi)).collect();
    Ok(TriangleMesh {
        positions: limit,
        indices,
        normals: Some(normals),
        uvs: None,
        flip_orientation: mesh.flip_orientation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A regular octahedron (every vertex of valence 4), wound outwards.
    fn octahedron() -> TriangleMesh {
        let positions = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        let indices = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        TriangleMesh { positions, indices, ..Default::default() }
    }

    #[test]
    fn each_level_splits_every_triangle_in_four_and_keeps_a_closed_mesh_closed() {
        for levels in 0..4 {
            let m = loop_subdivide(&octahedron(), levels, MAX_TRIANGLES).unwrap();
            assert_eq!(m.indices.len(), 8 << (2 * levels));
            // Euler: V − E + F = 2 for a closed genus-0 mesh, E = 3F/2.
            assert_eq!(m.positions.len() as i64 - 3 * m.indices.len() as i64 / 2 + m.indices.len() as i64, 2);
            assert!(Edges::of(&m.indices).unwrap().edges.iter().all(|e| !e.is_boundary()));
        }
    }

    /// An irregular closed mesh: a cube's corners, displaced, with its faces split on
    /// alternating diagonals and a pyramid on one face (valences 3 to 6).
    fn lumpy_box() -> TriangleMesh {
        let mut positions: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .enumerate()
            .map(|(i, p)| p + 0.07 * Vec3::new((i as f32 * 1.3).sin(), (i as f32 * 2.1).cos(), (i as f32 * 0.7).sin()))
            .collect();
        positions.push(Vec3::new(0.5, 0.5, 1.6));
        let indices = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 8],
            [5, 7, 8],
            [7, 6, 8],
            [6, 4, 8],
            [0, 1, 5],
            [0, 5, 4],
            [2, 6, 7],
            [2, 7, 3],
            [0, 4, 6],
            [0, 6, 2],
            [1, 3, 7],
            [1, 7, 5],
        ];
        TriangleMesh { positions, indices, ..Default::default() }
    }

    /// The lumpy box without its pyramid: a boundary loop of four vertices of valence 4 and 5.
    fn open_box() -> TriangleMesh {
        let mut m = lumpy_box();
        m.indices.retain(|t| !t.contains(&8));
        m
    }

    /// A 5×5-vertex height field (boundary valences 2 to 4, interior 6), not flat.
    fn hill() -> TriangleMesh {
        let positions = (0..25)
            .map(|i| {
                let (x, y) = ((i % 5) as f32, (i / 5) as f32);
                Vec3::new(x, y, 0.3 * (x * 1.1).sin() * (y * 0.8).cos() + 0.05 * x * y)
            })
            .collect();
        let mut indices = Vec::new();
        for y in 0..4 {
            for x in 0..4 {
                let v = y * 5 + x;
                indices.push([v, v + 1, v + 6]);
                indices.push([v, v + 6, v + 5]);
            }
        }
        TriangleMesh { positions, indices, ..Default::default() }
    }

    /// A vertex keeps its index through every level (the even vertices come first) and its limit
    /// point is the surface's, not the level's: the limit masks applied after 0, 1, 2 or 3
    /// levels must give the same point for each control vertex, and inside the mesh the same
    /// normal. This holds only if the even rules, the limit masks (⅙ on a boundary, not pbrt's
    /// ⅕) and the tangent masks belong together. On a boundary vertex of more than three
    /// triangles the tangent across it (Hoppe et al.'s mask) is not an exact eigenvector of these
    /// rules: its normal converges, halving its angle a level.
    #[test]
    fn a_control_vertexs_limit_point_and_normal_do_not_depend_on_the_level() {
        for (name, mesh) in
            [("octahedron", octahedron()), ("lumpy box", lumpy_box()), ("open box", open_box()), ("hill", hill())]
        {
            let at = |levels| loop_subdivide(&mesh, levels, MAX_TRIANGLES).unwrap();
            let boundary = stars(&mesh.positions, &Edges::of(&mesh.indices).unwrap().edges).unwrap();
            let (coarse, finest) = (at(0), at(5));
            let angle = |a: Vec3, b: Vec3| a.dot(b).clamp(-1.0, 1.0).acos().to_degrees();
            let mut boundary_angles = Vec::new();
            for levels in 1..4 {
                let fine = at(levels);
                let mut worst = 0.0f32;
                for (v, star) in boundary.iter().enumerate() {
                    let (p0, p) = (coarse.positions[v], fine.positions[v]);
                    assert!((p - p0).length() < 1e-5, "{name}, vertex {v} after {levels}: {p} against {p0}");
                    let n = fine.normals.as_ref().unwrap()[v];
                    if star.boundary_count == 2 {
                        worst = worst.max(angle(n, finest.normals.as_ref().unwrap()[v]));
                    } else {
                        let n0 = coarse.normals.as_ref().unwrap()[v];
                        assert!(n.dot(n0) > 1.0 - 1e-5, "{name}, vertex {v} after {levels}: normal {n} against {n0}");
                    }
                }
                boundary_angles.push(worst);
            }
            if boundary.iter().any(|s| s.boundary_count == 2) {
                let [one, _, three] = boundary_angles[..] else { unreachable!() };
                // Exact (to f32) where every boundary vertex has at most three triangles.
                let converging = three < 0.35 * one || one < 0.1;
                assert!(converging && three < 2.0, "{name}: boundary normals off by {boundary_angles:?} degrees");
            }
        }
        // The octahedron's corners: χ = 1/8 for valence 4, so half way to the centre, facing out.
        let m = loop_subdivide(&octahedron(), 2, MAX_TRIANGLES).unwrap();
        for (v, axis) in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z].into_iter().enumerate() {
            assert!((m.positions[v] - 0.5 * axis).length() < 1e-6);
            assert!(m.normals.as_ref().unwrap()[v].dot(axis) > 1.0 - 1e-6);
        }
    }

    /// Every normal of the subdivided closed meshes faces out (the side the control triangles'
    /// winding faces): against the direction from the centre for the octahedron, against the
    /// triangles around it for the lumpy box.
    #[test]
    fn limit_normals_face_the_winding_side() {
        let m = loop_subdivide(&octahedron(), 3, MAX_TRIANGLES).unwrap();
        for (p, n) in m.positions.iter().zip(m.normals.as_ref().unwrap()) {
            assert!((n.length() - 1.0).abs() < 1e-5);
            assert!(n.dot(p.normalize()) > 0.9, "normal {n} at {p}");
        }
        let m = loop_subdivide(&lumpy_box(), 2, MAX_TRIANGLES).unwrap();
        let normals = m.normals.as_ref().unwrap();
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let face = (b - a).cross(c - a).normalize();
            assert!(t.iter().all(|&i| normals[i as usize].dot(face) > 0.5), "triangle {t:?}");
        }
    }

    /// Loop's rules reproduce planes: a flat grid stays flat with the plane's normal, inside its
    /// outline; a boundary vertex between collinear neighbours stays where it is.
    #[test]
    fn a_flat_patch_stays_flat_with_the_planes_normal() {
        // A 3×3-vertex grid in z = 0, wound counter-clockwise seen from +z.
        let positions = (0..9).map(|i| Vec3::new((i % 3) as f32, (i / 3) as f32, 0.0)).collect();
        let mut indices = Vec::new();
        for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let v = y * 3 + x;
            indices.push([v, v + 1, v + 4]);
            indices.push([v, v + 4, v + 3]);
        }
        let m = loop_subdivide(&TriangleMesh { positions, indices, ..Default::default() }, 2, MAX_TRIANGLES).unwrap();
        for (p, n) in m.positions.iter().zip(m.normals.as_ref().unwrap()) {
            assert!(p.z.abs() < 1e-6);
            assert!((n.z - 1.0).abs() < 1e-5, "normal {n} at {p}");
            assert!((-1e-6..=2.0 + 1e-6).contains(&p.x) && (-1e-6..=2.0 + 1e-6).contains(&p.y));
        }
        assert!((m.positions[1] - Vec3::X).length() < 1e-6);
        // A corner is rounded: ⅔ of it and ⅙ of each boundary neighbour.
        assert!((m.positions[0] - Vec3::new(1.0 / 6.0, 1.0 / 6.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn meshes_the_rules_cannot_read_are_refused() {
        // Two triangles wound the same way across their shared edge.
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let flipped =
            TriangleMesh { positions: positions.clone(), indices: vec![[0, 1, 2], [0, 1, 3]], ..Default::default() };
        assert!(matches!(loop_subdivide(&flipped, 1, MAX_TRIANGLES), Err(SubdivisionError::NotManifold(_))));
        // Three triangles on one edge.
        let mut p3 = positions.clone();
        p3.push(Vec3::Z);
        let fin = TriangleMesh { positions: p3, indices: vec![[0, 1, 2], [1, 0, 3], [1, 0, 4]], ..Default::default() };
        assert!(matches!(loop_subdivide(&fin, 1, MAX_TRIANGLES), Err(SubdivisionError::NotManifold(_))));
        // Two fans touching at one vertex (a bow tie).
        let bow = vec![Vec3::ZERO, Vec3::X, Vec3::Y, -Vec3::X, -Vec3::Y];
        let tie = TriangleMesh { positions: bow, indices: vec![[0, 1, 2], [0, 3, 4]], ..Default::default() };
        assert!(matches!(loop_subdivide(&tie, 1, MAX_TRIANGLES), Err(SubdivisionError::NotManifold(_))));
        // Too many triangles.
        assert!(matches!(loop_subdivide(&octahedron(), 11, MAX_TRIANGLES), Err(SubdivisionError::TooLarge { .. })));
        assert!(matches!(
            loop_subdivide(&octahedron(), u32::MAX, MAX_TRIANGLES),
            Err(SubdivisionError::TooLarge { .. })
        ));
        // A smaller budget (the fuzzing entry point's) holds too: 8 · 4³ = 512 triangles.
        assert!(matches!(loop_subdivide(&octahedron(), 3, 511), Err(SubdivisionError::TooLarge { max: 511, .. })));
        assert_eq!(loop_subdivide(&octahedron(), 3, 512).unwrap().indices.len(), 512);
    }

    #[test]
    fn a_triangle_that_repeats_a_vertex_is_dropped() {
        let mut m = octahedron();
        m.indices.push([0, 0, 1]);
        assert_eq!(loop_subdivide(&m, 1, MAX_TRIANGLES).unwrap().indices.len(), 32);
    }
}
