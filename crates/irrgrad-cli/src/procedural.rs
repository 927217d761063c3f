//! Procedural large meshes for benchmarks and scale tests: a fractal terrain heightfield of any
//! triangle count, written as binary PLY so any scene can `plymesh` it.
use glam::Vec3;
use irrgrad::film::{write_atomically, OutputError};
use irrgrad::scene::TriangleMesh;
use irrgrad_math::sampler::{hash3, to_unit};
use std::io::Write;
use std::path::Path;

/// Value noise at integer lattice point (i, j) of octave `o`, in [-1, 1).
fn lattice(i: i64, j: i64, o: u64) -> f32 {
    to_unit(hash3(i as u64, j as u64, o)) * 2.0 - 1.0
}

/// Smoothly interpolated value noise with `octaves` octaves (each half the amplitude).
fn fractal_height(x: f32, z: f32, octaves: u32) -> f32 {
    let (mut sum, mut amplitude, mut frequency) = (0.0, 0.5, 2.0);
    for o in 0..octaves {
        let (fx, fz) = (x * frequency, z * frequency);
        let (i, j) = (fx.floor(), fz.floor());
        let (tx, tz) = (fx - i, fz - j);
        let (sx, sz) = (tx * tx * (3.0 - 2.0 * tx), tz * tz * (3.0 - 2.0 * tz));
        let (i, j) = (i as i64, j as i64);
        let a = lattice(i, j, o as u64) + (lattice(i + 1, j, o as u64) - lattice(i, j, o as u64)) * sx;
        let b = lattice(i, j + 1, o as u64) + (lattice(i + 1, j + 1, o as u64) - lattice(i, j + 1, o as u64)) * sx;
        sum += amplitude * (a + (b - a) * sz);
        amplitude *= 0.5;
        frequency *= 2.0;
    }
    sum
}

/// A terrain over x, z ∈ [-1, 1] with about `triangles` triangles (2 per grid cell), heights
/// within ±0.3, upward-facing winding.
pub fn terrain(triangles: usize) -> TriangleMesh {
    let cells = ((triangles.max(2) / 2) as f64).sqrt().ceil() as u32;
    let n = cells + 1;
    let mut positions = Vec::with_capacity((n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let (x, z) = (-1.0 + 2.0 * i as f32 / cells as f32, -1.0 + 2.0 * j as f32 / cells as f32);
            positions.push(Vec3::new(x, 0.3 * fractal_height(x, z, 8), z));
        }
    }
    let mut indices = Vec::with_capacity((2 * cells * cells) as usize);
    for j in 0..cells {
        for i in 0..cells {
            let v = j * n + i;
            indices.push([v, v + n, v + 1]);
            indices.push([v + 1, v + n, v + n + 1]);
        }
    }
    TriangleMesh { positions, indices, normals: None, uvs: None, flip_orientation: false }
}

/// The most triangles `generate` makes: about 3.8 GB of PLY and 3.6 GB of memory, which fits
/// the machines this runs on; more is almost surely a typo (`--triangles 1000000000000`).
pub const MAX_TRIANGLES: usize = 200_000_000;

/// Why a requested terrain size is refused.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error("--triangles must be at least 1")]
    Zero,
    #[error("--triangles {requested} is above the limit of {limit} (the PLY file would be about {size})")]
    TooMany { requested: usize, limit: usize, size: String },
}

/// The size in bytes of the binary PLY that [`terrain`]`(triangles)` + [`write_ply`] make.
pub fn ply_size(triangles: usize) -> f64 {
    let cells = ((triangles.max(2) / 2) as f64).sqrt().ceil();
    let vertices = (cells + 1.0) * (cells + 1.0);
    200.0 + vertices * 12.0 + 2.0 * cells * cells * 13.0
}

/// Checks a `generate --triangles` count: at least 1, at most [`MAX_TRIANGLES`].
pub fn check_triangle_count(triangles: usize) -> Result<(), GenerateError> {
    if triangles == 0 {
        return Err(GenerateError::Zero);
    }
    if triangles > MAX_TRIANGLES {
        let bytes = ply_size(triangles);
        let size = match bytes {
            b if b >= 1e12 => format!("{:.1} TB", b / 1e12),
            b => format!("{:.1} GB", b / 1e9),
        };
        return Err(GenerateError::TooMany { requested: triangles, limit: MAX_TRIANGLES, size });
    }
    Ok(())
}

/// Writes a mesh as binary little-endian PLY (float x y z; uchar/uint vertex_indices).
pub fn write_ply(mesh: &TriangleMesh, path: &Path) -> Result<(), OutputError> {
    write_atomically(path, |file| {
        let mut out = std::io::BufWriter::new(file);
        let header = format!(
            "ply\nformat binary_little_endian 1.0\ncomment irrgrad procedural mesh\nelement vertex {}\n\
             property float x\nproperty float y\nproperty float z\nelement face {}\n\
             property list uchar uint vertex_indices\nend_header\n",
            mesh.positions.len(),
            mesh.indices.len()
        );
        let mut write = || -> std::io::Result<()> {
            out.write_all(header.as_bytes())?;
            for p in &mesh.positions {
                for c in p.to_array() {
                    out.write_all(&c.to_le_bytes())?;
                }
            }
            for t in &mesh.indices {
                out.write_all(&[3u8])?;
                for i in t {
                    out.write_all(&i.to_le_bytes())?;
                }
            }
            out.flush()
        };
        write().map_err(|e| e.to_string())
    })
}
