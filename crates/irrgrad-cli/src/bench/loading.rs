//! `irrgrad bench --loading`: how fast one big mesh loads from each format that can hold it.
//!
//! A height-field grid with normals and texture coordinates (about `--loading-mb` MB on disk,
//! default 1024) is written to a temporary folder four ways: a binary PLY referenced from a
//! small pbrt file (the baseline, "the PLY path"), a `.glb`, a `.gltf` with its `.bin`, and a
//! Mitsuba 3 XML file referencing the same PLY. Each is then loaded as `irrgrad render` loads
//! it ([`irrgrad::scene::load`]: read, parse, build the description, the renderability checks),
//! the arms taking turns and the fastest of `repeats` kept, and the Embree scene is built from
//! each description (timed apart). Only one description is alive at a time, and the mesh
//! written is dropped before the first load; the process's peak resident memory during each load
//! is reported over the bytes read (about 2: the file and the description, each read once). The
//! folder is removed afterwards.
use super::{fastest_in_turns, BenchError, Row};
use crate::app::build_world;
use irrgrad::scene::{self, Geometry, SceneDescription};
use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What [`loading_table`] measures.
#[derive(Clone, Debug)]
pub struct LoadingBench {
    /// About this many MB (2²⁰ bytes) per mesh file.
    pub megabytes: u64,
    /// Loads per arm (the fastest is kept).
    pub repeats: u32,
    /// Whether to build the Embree scene of each description too.
    pub bvh: bool,
}

impl Default for LoadingBench {
    fn default() -> Self {
        LoadingBench { megabytes: 1024, repeats: 3, bvh: true }
    }
}

/// Bytes a grid vertex costs in the PLY file: 8 floats, and its two triangles (a count byte
/// and three 4-byte indices each). The glTF buffer is 56 bytes a vertex, about the same.
const PLY_BYTES_PER_VERTEX: u64 = 32 + 2 * 13;

/// The grid written: `side` × `side` vertices.
struct Grid {
    side: u32,
}

impl Grid {
    fn of_megabytes(mb: u64) -> Grid {
        let vertices = (mb << 20) / PLY_BYTES_PER_VERTEX;
        Grid { side: ((vertices as f64).sqrt() as u32).max(2) }
    }
    fn vertices(&self) -> u64 {
        self.side as u64 * self.side as u64
    }
    fn triangles(&self) -> u64 {
        2 * (self.side as u64 - 1) * (self.side as u64 - 1)
    }
    /// Vertex `i`: position, unit normal, uv. A gentle height field over the unit square.
    fn vertex(&self, i: u64) -> ([f32; 3], [f32; 3], [f32; 2]) {
        let n = (self.side - 1) as f32;
        let (u, v) = ((i % self.side as u64) as f32 / n, (i / self.side as u64) as f32 / n);
        let (a, b) = (std::f32::consts::TAU * 3.0, std::f32::consts::TAU * 2.0);
        let h = 0.05 * (a * u).sin() * (b * v).cos();
        let (dhdu, dhdv) = (0.05 * a * (a * u).cos() * (b * v).cos(), -0.05 * b * (a * u).sin() * (b * v).sin());
        let len = (dhdu * dhdu + dhdv * dhdv + 1.0).sqrt();
        ([u, v, h], [-dhdu / len, -dhdv / len, 1.0 / len], [u, v])
    }
    /// Triangle `t`: two per grid cell, counter-clockwise seen from +z.
    fn triangle(&self, t: u64) -> [u32; 3] {
        let (cell, second) = (t / 2, t % 2 == 1);
        let s = self.side as u64;
        let (x, y) = (cell % (s - 1), cell / (s - 1));
        let at = |dx: u64, dy: u64| ((y + dy) * s + x + dx) as u32;
        if second {
            [at(1, 0), at(1, 1), at(0, 1)]
        } else {
            [at(0, 0), at(1, 0), at(0, 1)]
        }
    }
}

/// The temporary folder, removed when dropped (also when a step fails).
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io { path: path.display().to_string(), source }
}

/// Writes a file through a large buffer.
fn write_file(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<(), BenchError> {
    let file = std::fs::File::create(path).map_err(io_error(path))?;
    let mut w = BufWriter::with_capacity(1 << 22, file);
    fill(&mut w).and_then(|_| w.flush()).map_err(io_error(path))
}

fn write_ply(grid: &Grid, w: &mut dyn Write) -> std::io::Result<()> {
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment irrgrad bench --loading\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n\
         property float nz\nproperty float u\nproperty float v\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        grid.vertices(),
        grid.triangles()
    )?;
    let mut rec = [0u8; 32];
    for i in 0..grid.vertices() {
        let (p, n, t) = grid.vertex(i);
        for (k, x) in p.iter().chain(&n).chain(&t).enumerate() {
            rec[4 * k..4 * k + 4].copy_from_slice(&x.to_le_bytes());
        }
        w.write_all(&rec)?;
    }
    let mut face = [3u8; 13];
    for t in 0..grid.triangles() {
        for (k, v) in grid.triangle(t).iter().enumerate() {
            face[1 + 4 * k..5 + 4 * k].copy_from_slice(&v.to_le_bytes());
        }
        w.write_all(&face)?;
    }
    Ok(())
}

/// The glTF buffer: positions, normals, uvs (each tightly packed), then u32 indices.
fn bin_layout(grid: &Grid) -> [(u64, u64); 4] {
    let v = grid.vertices();
    let sizes = [12 * v, 12 * v, 8 * v, 12 * grid.triangles()];
    let mut at = 0;
    sizes.map(|len| {
        let view = (at, len);
        at += len;
        view
    })
}

fn write_bin(grid: &Grid, w: &mut dyn Write) -> std::io::Result<()> {
    let mut chunk = Vec::with_capacity(1 << 20);
    let flush = |chunk: &mut Vec<u8>, w: &mut dyn Write, force: bool| -> std::io::Result<()> {
        if force || chunk.len() >= 1 << 20 {
            w.write_all(chunk)?;
            chunk.clear();
        }
        Ok(())
    };
    for attribute in 0..3 {
        for i in 0..grid.vertices() {
            let (p, n, t) = grid.vertex(i);
            let values: &[f32] = match attribute {
                0 => &p,
                1 => &n,
                _ => &t,
            };
            for x in values {
                chunk.extend_from_slice(&x.to_le_bytes());
            }
            flush(&mut chunk, w, false)?;
        }
    }
    for t in 0..grid.triangles() {
        for v in grid.triangle(t) {
            chunk.extend_from_slice(&v.to_le_bytes());
        }
        flush(&mut chunk, w, false)?;
    }
    flush(&mut chunk, w, true)
}

/// The glTF JSON of the grid: one mesh, a node placing it, a directional light from above.
fn gltf_json(grid: &Grid, uri: Option<&str>) -> Vec<u8> {
    let layout = bin_layout(grid);
    let total = layout[3].0 + layout[3].1;
    let views: Vec<serde_json::Value> = layout
        .iter()
        .map(|&(offset, length)| serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": length}))
        .collect();
    let mut buffer = serde_json::json!({"byteLength": total});
    if let Some(uri) = uri {
        buffer["uri"] = uri.into();
    }
    let v = grid.vertices();
    let doc = serde_json::json!({
        "asset": {"version": "2.0", "generator": "irrgrad bench --loading"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 3.0}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3}]}],
        "buffers": [buffer],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": v, "type": "VEC3",
             "min": [0.0, 0.0, -0.05], "max": [1.0, 1.0, 0.05]},
            {"bufferView": 1, "componentType": 5126, "count": v, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": v, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5125, "count": 3 * grid.triangles(), "type": "SCALAR"},
        ],
    });
    serde_json::to_vec(&doc).unwrap_or_default()
}

fn write_glb(grid: &Grid, w: &mut dyn Write) -> std::io::Result<()> {
    let mut json = gltf_json(grid, None);
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let layout = bin_layout(grid);
    let bin = layout[3].0 + layout[3].1;
    let total = 12 + 8 + json.len() as u64 + 8 + bin;
    let too_big = || std::io::Error::other(format!("a GLB of {total} bytes is over the format's 4 GiB"));
    let total32 = u32::try_from(total).map_err(|_| too_big())?;
    w.write_all(b"glTF")?;
    w.write_all(&2u32.to_le_bytes())?;
    w.write_all(&total32.to_le_bytes())?;
    w.write_all(&(json.len() as u32).to_le_bytes())?;
    w.write_all(b"JSON")?;
    w.write_all(&json)?;
    w.write_all(&(bin as u32).to_le_bytes())?;
    w.write_all(b"BIN\0")?;
    write_bin(grid, w)
}

const PBRT: &str = "LookAt 0.5 -0.6 1.2  0.5 0.5 0  0 0 1\nCamera \"perspective\" \"float fov\" [45]\n\
Film \"image\" \"integer xresolution\" [256] \"integer yresolution\" [256]\nWorldBegin\n\
LightSource \"distant\" \"point from\" [0 0 1] \"point to\" [0 0 0] \"rgb L\" [3 3 3]\n\
Shape \"plymesh\" \"string filename\" \"mesh.ply\"\n";

const MITSUBA: &str = r#"<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0.5, -0.6, 1.2" target="0.5, 0.5, 0" up="0, 0, 1"/></transform>
    <film type="hdrfilm"><integer name="width" value="256"/><integer name="height" value="256"/></film>
  </sensor>
  <emitter type="directional"><vector name="direction" value="0, 0, -1"/><rgb name="irradiance" value="3"/></emitter>
  <shape type="ply"><string name="filename" value="mesh.ply"/></shape>
</scene>
"#;

/// One way of writing the mesh: its name, the file `irrgrad render` is given.
struct Arm {
    name: &'static str,
    scene: PathBuf,
}

/// Writes every file into `dir`; returns the arms, PLY path first.
fn write_files(grid: &Grid, dir: &Path) -> Result<Vec<Arm>, BenchError> {
    let text = |name: &str, text: &str| -> Result<PathBuf, BenchError> {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(io_error(&path))?;
        Ok(path)
    };
    write_file(&dir.join("mesh.ply"), |w| write_ply(grid, w))?;
    write_file(&dir.join("mesh.bin"), |w| write_bin(grid, w))?;
    write_file(&dir.join("mesh.glb"), |w| write_glb(grid, w))?;
    let gltf = dir.join("mesh.gltf");
    std::fs::write(&gltf, gltf_json(grid, Some("mesh.bin"))).map_err(io_error(&gltf))?;
    Ok(vec![
        Arm { name: "pbrt + PLY", scene: text("mesh.pbrt", PBRT)? },
        Arm { name: "glb", scene: dir.join("mesh.glb") },
        Arm { name: "gltf + bin", scene: gltf },
        Arm { name: "Mitsuba + PLY", scene: text("mesh.xml", MITSUBA)? },
    ])
}

/// What one load gave: the counts that must agree between the arms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Loaded {
    vertices: usize,
    triangles: usize,
    /// Bytes of every file the load read.
    bytes: u64,
    /// The process's peak resident memory during the load, in bytes (Linux only).
    peak: Option<u64>,
}

/// Resets the process's peak resident set size (Linux: `clear_refs` 5), so that the next
/// [`peak_rss`] is the peak since now; `false` where that is not possible.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The process's peak resident set size (`VmHWM`), in bytes.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb << 10)
}

fn summary(desc: &SceneDescription) -> Loaded {
    let vertices = desc
        .shapes
        .iter()
        .map(|s| match &s.geometry {
            Geometry::Triangles(m) => m.positions.len(),
            Geometry::Sphere { .. } => 0,
        })
        .sum();
    let bytes = desc.inputs.iter().filter_map(|p| std::fs::metadata(p).ok()).map(|m| m.len()).sum();
    Loaded { vertices, triangles: desc.triangle_count(), bytes, peak: None }
}

/// The loading rows and a note on the files, or an error.
pub fn loading_rows(b: &LoadingBench) -> Result<(Vec<Row>, String), BenchError> {
    let grid = Grid::of_megabytes(b.megabytes.max(1));
    let dir = TempDir(std::env::temp_dir().join(format!("irrgrad-loading-{}", std::process::id())));
    std::fs::create_dir_all(&dir.0).map_err(io_error(&dir.0))?;
    let t0 = Instant::now();
    let arms = write_files(&grid, &dir.0)?;
    let write_s = t0.elapsed().as_secs_f64();
    let mut note = String::new();
    let _ = writeln!(
        note,
        "\nLoading: a {side} × {side} grid ({} vertices, {} triangles; normals and uvs) written in {write_s:.1} s to {}:",
        grid.vertices(),
        grid.triangles(),
        dir.0.display(),
        side = grid.side
    );
    for name in ["mesh.ply", "mesh.glb", "mesh.gltf", "mesh.bin", "mesh.pbrt", "mesh.xml"] {
        let len = std::fs::metadata(dir.0.join(name)).map(|m| m.len()).unwrap_or(0);
        let _ = writeln!(note, "  {name}: {:.1} MB", len as f64 / (1u64 << 20) as f64);
    }
    let loads = fastest_in_turns(&arms, b.repeats.max(1), f64::INFINITY, |arm| {
        let measured = reset_peak_rss();
        let t = Instant::now();
        let desc = scene::load(&arm.scene)?;
        let seconds = t.elapsed().as_secs_f64();
        let peak = if measured { peak_rss() } else { None };
        Ok((seconds, Loaded { peak, ..summary(&desc) }))
    })?;
    let first = loads[0].1;
    for (arm, (_, got)) in arms.iter().zip(&loads) {
        if (got.vertices, got.triangles) != (first.vertices, first.triangles) {
            return Err(BenchError::Mismatch(format!(
                "{}: {} vertices and {} triangles, the PLY path {} and {}",
                arm.name, got.vertices, got.triangles, first.vertices, first.triangles
            )));
        }
    }
    let scene = format!("loading {} MB", b.megabytes);
    let row = |metric: String, value: f64, unit: &'static str| Row { scene: scene.clone(), metric, value, unit };
    let mut rows = Vec::new();
    let baseline = loads[0].0;
    for (arm, (seconds, got)) in arms.iter().zip(&loads) {
        rows.push(row(format!("{} load", arm.name), *seconds, "s"));
        rows.push(row(format!("{} MB/s", arm.name), got.bytes as f64 / (1u64 << 20) as f64 / seconds, "MB/s"));
        rows.push(row(format!("{} / PLY path", arm.name), seconds / baseline, "ratio"));
        if let Some(peak) = got.peak {
            rows.push(row(format!("{} peak RSS / input", arm.name), peak as f64 / got.bytes as f64, "ratio"));
        }
    }
    if b.bvh {
        for arm in &arms {
            let desc = scene::load(&arm.scene)?;
            let t = Instant::now();
            let built = build_world(&desc, arm.name, 256, 256)?;
            rows.push(row(format!("{} BVH build", arm.name), t.elapsed().as_secs_f64(), "s"));
            drop(built);
        }
    }
    Ok((rows, note))
}

/// The loading rows as a table (`irrgrad bench --loading`).
pub fn loading_table(b: &LoadingBench) -> Result<String, BenchError> {
    let (rows, note) = loading_rows(b)?;
    Ok(format!("irrgrad bench --loading ({} MB, fastest of {})\n{}{note}", b.megabytes, b.repeats, super::table(&rows)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_consistent() {
        let g = Grid { side: 4 };
        assert_eq!((g.vertices(), g.triangles()), (16, 18));
        for t in 0..g.triangles() {
            let [a, b, c] = g.triangle(t).map(|i| glam::Vec3::from(g.vertex(i as u64).0));
            let n = (b - a).cross(c - a);
            assert!(n.z > 0.0, "triangle {t} faces +z");
        }
        let (_, n, _) = g.vertex(5);
        assert!((glam::Vec3::from(n).length() - 1.0).abs() < 1e-6);
        assert_eq!(Grid::of_megabytes(1024).side, 4302);
    }
}
