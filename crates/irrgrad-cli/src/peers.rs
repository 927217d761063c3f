//! Peer renderers on the write-up scene: POV-Ray 3.7 radiosity and Radiance's `rpict`, run
//! when installed, timed, their images read back (Radiance RGBE `.hdr`, which both write), and
//! graded as irrgrad's own orders are: mean absolute relative error of luminance against
//! the brute-force same-sample reference, over pixels away from silhouettes and shadow edges
//! ([`edge_mask`]).
//!
//! The scene files are `scenes/writeup.pov` and `scenes/writeup.rad` + `scenes/writeup.vf`,
//! written from the same published dimensions as `scenes/writeup.pbrt`, and
//! `scenes/cornell-box.pov` beside `scenes/cornell-box.pbrt` (their comments derive the light
//! units). Finding the programs: `povray` on `PATH` (or `IRRGRAD_POVRAY`); Radiance's
//! `rpict`, `oconv` and `lookamb` in `IRRGRAD_RADIANCE_BIN`, else on `PATH`, else the binaries
//! the PyPI package `pyradiance` ships (asked of `python3` and of `venv/bin/python` in the
//! lab's work folder, [`crate::dirs`]).
use glam::{Vec2, Vec3};
use irrgrad::embree::Coherence;
use irrgrad::world::World;
use irrgrad_math::metrics::EPSILON;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Why a peer could not be run or read.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{program} failed ({status}): {tail}")]
    Failed { program: String, status: String, tail: String },
    #[error("{path}: not a Radiance RGBE picture: {why}")]
    Hdr { path: String, why: &'static str },
    #[error("{path}: is {width}x{height}, expected {expected}x{expected}")]
    Size { path: String, width: u32, height: u32, expected: u32 },
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> PeerError + '_ {
    move |source| PeerError::Io { path: path.display().to_string(), source }
}

/// The peer renderers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Peer {
    PovRay,
    Radiance,
}

impl Peer {
    pub const ALL: [Peer; 2] = [Peer::PovRay, Peer::Radiance];

    pub fn name(self) -> &'static str {
        match self {
            Peer::PovRay => "POV-Ray 3.7 radiosity",
            Peer::Radiance => "Radiance rpict -ab 1 -aa 0.1 -ad 512",
        }
    }

    /// How to install it, for the "not installed" line.
    pub fn install_hint(self) -> &'static str {
        match self {
            Peer::PovRay => "apt-get install povray",
            Peer::Radiance => "pip install pyradiance (its rpict, oconv and lookamb are used)",
        }
    }
}

/// The scene files of the peers (under the lab's `scenes/`, [`crate::dirs`]).
pub fn scene_file(name: &str) -> PathBuf {
    crate::dirs::scene(name)
}

/// An executable called `name` on `PATH`.
pub fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(name)).find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// `povray`: `IRRGRAD_POVRAY`, else on `PATH`.
pub fn find_povray() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("IRRGRAD_POVRAY").map(PathBuf::from) {
        return is_executable(&p).then_some(p);
    }
    on_path("povray")
}

/// Radiance's programs and the folder of its function files (`RAYPATH`).
#[derive(Clone, Debug)]
pub struct RadianceTools {
    pub bin: PathBuf,
    /// `pyradiance/lib` (rayinit.cal and friends), when the binaries come from pyradiance.
    pub lib: Option<PathBuf>,
}

impl RadianceTools {
    fn program(&self, name: &str) -> PathBuf {
        self.bin.join(name)
    }
    /// `name` with `RAYPATH` set; under `nice -n 10` when `nice`.
    fn command(&self, name: &str, nice: bool) -> Command {
        let mut c = niced(&self.program(name), nice);
        let mut raypath = vec![PathBuf::from(".")];
        raypath.extend(self.lib.clone());
        if let Some(old) = std::env::var_os("RAYPATH") {
            raypath.extend(std::env::split_paths(&old));
        }
        if let Ok(joined) = std::env::join_paths(raypath) {
            c.env("RAYPATH", joined);
        }
        c
    }
}

/// Radiance: `IRRGRAD_RADIANCE_BIN`, else `rpict` on `PATH`, else pyradiance's binaries.
pub fn find_radiance() -> Option<RadianceTools> {
    let complete = |bin: &Path| ["rpict", "oconv", "lookamb"].iter().all(|n| is_executable(&bin.join(n)));
    if let Some(bin) = std::env::var_os("IRRGRAD_RADIANCE_BIN").map(PathBuf::from) {
        return complete(&bin).then(|| RadianceTools { lib: Some(bin.join("../lib")), bin });
    }
    if let Some(bin) = on_path("rpict").and_then(|p| p.parent().map(Path::to_path_buf)) {
        if complete(&bin) {
            return Some(RadianceTools { bin, lib: None });
        }
    }
    let venv = crate::dirs::work("venv/bin/python");
    for python in [PathBuf::from("python3"), venv] {
        let out = Command::new(&python)
            .args(["-c", "import os, pyradiance; print(os.path.dirname(pyradiance.__file__))"])
            .output();
        if let Some(out) = out.ok().filter(|o| o.status.success()) {
            let root = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
            if complete(&root.join("bin")) {
                return Some(RadianceTools { bin: root.join("bin"), lib: Some(root.join("lib")) });
            }
        }
    }
    None
}

/// One peer render.
#[derive(Clone, Debug)]
pub struct PeerRun {
    pub peer: Peer,
    /// Wall time of the render command(s) (POV-Ray: parse + radiosity + trace; Radiance:
    /// `oconv` + `rpict`).
    pub seconds: f64,
    pub threads: usize,
    /// Irradiance records: POV-Ray's "Radiosity samples calculated", Radiance's ambient values
    /// (entries of the `-af` file, counted with `lookamb`).
    pub records: Option<u64>,
    /// The command line, for the report.
    pub command: String,
    /// Linear RGB, row-major from the top-left.
    pub pixels: Vec<Vec3>,
}

fn run_checked(mut cmd: Command, program: &str) -> Result<std::process::Output, PeerError> {
    let out = cmd.output().map_err(io_error(Path::new(program)))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: String =
            err.lines().rev().take(3).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join(" | ");
        return Err(PeerError::Failed { program: program.into(), status: out.status.to_string(), tail });
    }
    Ok(out)
}

fn niced(program: &Path, nice: bool) -> Command {
    if nice {
        let mut c = Command::new("nice");
        c.args(["-n", "10"]).arg(program);
        c
    } else {
        Command::new(program)
    }
}

/// Renders `scenes/<scene>` (`writeup.pov`, `cornell-box.pov`) at `size`² with POV-Ray
/// (`+WT<threads> -A +FH`, radiosity as in the scene file) in `dir`.
pub fn run_povray(
    povray: &Path,
    scene: &str,
    size: u32,
    threads: usize,
    dir: &Path,
    nice: bool,
) -> Result<PeerRun, PeerError> {
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let stem = scene.split('.').next().unwrap_or(scene);
    let image = dir.join(format!("povray-{stem}-{size}.hdr"));
    let scene = scene_file(scene);
    let mut cmd = niced(povray, nice);
    let args = [
        format!("+I{}", scene.display()),
        format!("+O{}", image.display()),
        format!("+W{size}"),
        format!("+H{size}"),
        format!("+WT{threads}"),
        "-A".into(),
        "+FH".into(),
        "-D".into(),
        "-V".into(),
    ];
    cmd.args(&args).current_dir(dir);
    let t0 = Instant::now();
    let out = run_checked(cmd, "povray")?;
    let seconds = t0.elapsed().as_secs_f64();
    let stats = String::from_utf8_lossy(&out.stderr);
    let records = stat_after(&stats, "Radiosity samples calculated:");
    let pixels = read_hdr_file(&image, size)?;
    Ok(PeerRun { peer: Peer::PovRay, seconds, threads, records, command: format!("povray {}", args.join(" ")), pixels })
}

/// The first number after `label` in `text`.
pub fn stat_after(text: &str, label: &str) -> Option<u64> {
    let rest = &text[text.find(label)? + label.len()..];
    rest.split_whitespace().next()?.parse().ok()
}

/// Renders `scenes/writeup.rad` with `rpict -ab 1 -aa 0.1 -ad 512` (one thread; other
/// options at Radiance's defaults) at `size`² in `dir`, and counts its ambient values.
pub fn run_radiance(tools: &RadianceTools, size: u32, dir: &Path, nice: bool) -> Result<PeerRun, PeerError> {
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let (scene, view) = (scene_file("writeup.rad"), scene_file("writeup.vf"));
    let (octree, ambient, image) =
        (dir.join("writeup.oct"), dir.join(format!("rpict-{size}.amb")), dir.join(format!("rpict-{size}.hdr")));
    let _ = std::fs::remove_file(&ambient); // rpict would start from an old ambient file
    let t0 = Instant::now();
    let mut oconv = tools.command("oconv", nice);
    oconv.arg(&scene).current_dir(dir);
    let oct = run_checked(oconv, "oconv")?;
    std::fs::write(&octree, &oct.stdout).map_err(io_error(&octree))?;
    let s = size.to_string();
    let view = view.display().to_string();
    let amb = ambient.display().to_string();
    let args = ["-vf", &view, "-x", &s, "-y", &s, "-ab", "1", "-aa", "0.1", "-ad", "512", "-af", &amb];
    let mut rpict = tools.command("rpict", nice);
    rpict.args(args).arg(&octree).current_dir(dir);
    let out = run_checked(rpict, "rpict")?;
    let seconds = t0.elapsed().as_secs_f64();
    std::fs::write(&image, &out.stdout).map_err(io_error(&image))?;
    let mut lookamb = tools.command("lookamb", false);
    lookamb.args(["-h", "-d"]).arg(&ambient);
    let records = run_checked(lookamb, "lookamb")
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).lines().filter(|l| !l.trim().is_empty()).count() as u64);
    let rpict_args = args.join(" ");
    let pixels = read_hdr_file(&image, size)?;
    Ok(PeerRun {
        peer: Peer::Radiance,
        seconds,
        threads: 1,
        records,
        command: format!("oconv writeup.rad > writeup.oct; rpict {rpict_args} writeup.oct > rpict.hdr"),
        pixels,
    })
}

/// Reads a Radiance RGBE picture of `size`² (see [`read_hdr`]).
pub fn read_hdr_file(path: &Path, size: u32) -> Result<Vec<Vec3>, PeerError> {
    let bytes = std::fs::read(path).map_err(io_error(path))?;
    let (w, h, pixels) = read_hdr(&bytes).map_err(|why| PeerError::Hdr { path: path.display().to_string(), why })?;
    if (w, h) != (size, size) {
        return Err(PeerError::Size { path: path.display().to_string(), width: w, height: h, expected: size });
    }
    Ok(pixels)
}

/// Decodes a Radiance RGBE picture (`#?RADIANCE` / `#?RGBE` header, `-Y h +X w` orientation,
/// flat or run-length-encoded scanlines; `EXPOSURE` divided out): (width, height, linear RGB
/// row-major from the top-left).
pub fn read_hdr(bytes: &[u8]) -> Result<(u32, u32, Vec<Vec3>), &'static str> {
    if !bytes.starts_with(b"#?") {
        return Err("no #? signature");
    }
    let mut pos = 0;
    let line = |pos: &mut usize| -> Option<&[u8]> {
        let start = *pos;
        let end = start + bytes[start..].iter().position(|&b| b == b'\n')?;
        *pos = end + 1;
        Some(&bytes[start..end])
    };
    let mut exposure = 1.0f32;
    loop {
        let l = line(&mut pos).ok_or("header does not end")?;
        if l.is_empty() {
            break;
        }
        let text = String::from_utf8_lossy(l);
        if let Some(f) = text.strip_prefix("FORMAT=") {
            if f.trim() != "32-bit_rle_rgbe" {
                return Err("not 32-bit_rle_rgbe");
            }
        } else if let Some(e) = text.strip_prefix("EXPOSURE=") {
            exposure *= e.trim().parse::<f32>().map_err(|_| "bad EXPOSURE")?;
        }
    }
    let res = String::from_utf8_lossy(line(&mut pos).ok_or("no resolution line")?).to_string();
    let f: Vec<&str> = res.split_whitespace().collect();
    if f.len() != 4 || f[0] != "-Y" || f[2] != "+X" {
        return Err("only -Y h +X w pictures are read");
    }
    let (h, w): (u32, u32) = (f[1].parse().map_err(|_| "bad height")?, f[3].parse().map_err(|_| "bad width")?);
    if w == 0 || h == 0 || (w as u64) * (h as u64) > 1 << 28 {
        return Err("bad size");
    }
    let mut rgbe = vec![[0u8; 4]; (w * h) as usize];
    let data = &bytes[pos..];
    let mut i = 0;
    let byte = |i: &mut usize| -> Result<u8, &'static str> {
        let b = *data.get(*i).ok_or("truncated")?;
        *i += 1;
        Ok(b)
    };
    for row in rgbe.chunks_mut(w as usize) {
        let new_rle = (8..32768).contains(&w) && data.get(i..i + 2) == Some(&[2, 2]);
        if new_rle {
            let head = [byte(&mut i)?, byte(&mut i)?, byte(&mut i)?, byte(&mut i)?];
            if ((head[2] as u32) << 8 | head[3] as u32) != w {
                return Err("scanline width mismatch");
            }
            for c in 0..4 {
                let mut x = 0;
                while x < w as usize {
                    let n = byte(&mut i)? as usize;
                    if n > 128 {
                        let v = byte(&mut i)?;
                        let n = n - 128;
                        if x + n > w as usize {
                            return Err("run overflows scanline");
                        }
                        row[x..x + n].iter_mut().for_each(|p| p[c] = v);
                        x += n;
                    } else {
                        if n == 0 || x + n > w as usize {
                            return Err("bad literal count");
                        }
                        for p in &mut row[x..x + n] {
                            p[c] = byte(&mut i)?;
                        }
                        x += n;
                    }
                }
            }
        } else {
            // Flat pixels, with the old-style (1, 1, 1, n) repeat of the previous pixel.
            let (mut x, mut shift) = (0, 0);
            while x < w as usize {
                let p = [byte(&mut i)?, byte(&mut i)?, byte(&mut i)?, byte(&mut i)?];
                if p[..3] == [1, 1, 1] && x > 0 {
                    let n = (p[3] as usize) << shift;
                    if x + n > w as usize {
                        return Err("run overflows scanline");
                    }
                    let prev = row[x - 1];
                    row[x..x + n].iter_mut().for_each(|q| *q = prev);
                    x += n;
                    shift += 8;
                } else {
                    row[x] = p;
                    x += 1;
                    shift = 0;
                }
            }
        }
    }
    let pixels = rgbe
        .iter()
        .map(|p| {
            if p[3] == 0 {
                Vec3::ZERO
            } else {
                let f = (2.0f32).powi(p[3] as i32 - 136) / exposure;
                Vec3::new(p[0] as f32 + 0.5, p[1] as f32 + 0.5, p[2] as f32 + 0.5) * f
            }
        })
        .collect();
    Ok((w, h, pixels))
}

pub use irrgrad_math::metrics::luminance;

/// Relative luminance step between neighbours above which a pixel counts as on an edge.
pub const EDGE_LUMINANCE_STEP: f32 = 0.25;
/// Relative depth step between neighbours above which a pixel counts as on a silhouette.
pub const EDGE_DEPTH_STEP: f32 = 0.03;
/// Normals of neighbours further apart than this (cosine) make a crease.
pub const EDGE_NORMAL_COS: f32 = 0.9;

/// What the primary ray through each pixel centre hits: distance (infinite on a miss) and
/// unit normal (zero on a miss).
#[derive(Clone, Debug)]
pub struct GeometryBuffer {
    pub depth: Vec<f32>,
    pub normal: Vec<Vec3>,
}

/// The [`GeometryBuffer`] of `world`'s camera.
pub fn geometry_buffer(world: &World) -> GeometryBuffer {
    let (w, h) = (world.camera.width(), world.camera.height());
    let mut tracer = world.tracer();
    let hits: Vec<_> = (0..w * h)
        .map(|i| {
            let raster = Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            tracer.intersect(&world.camera.ray(raster), Coherence::Coherent)
        })
        .collect();
    GeometryBuffer {
        depth: hits.iter().map(|h| h.map_or(f32::INFINITY, |h| h.distance)).collect(),
        normal: hits.iter().map(|h| h.map_or(Vec3::ZERO, |h| h.normal)).collect(),
    }
}

/// Whether neighbours `i` and `j` lie across a geometric edge: a silhouette (relative depth
/// step above [`EDGE_DEPTH_STEP`], or one misses) or a crease (normals further apart than
/// [`EDGE_NORMAL_COS`]).
fn geometric_edge(g: &GeometryBuffer, i: usize, j: usize) -> bool {
    let (a, b) = (g.depth[i], g.depth[j]);
    a.is_finite() != b.is_finite()
        || (a.is_finite()
            && ((a - b).abs() > EDGE_DEPTH_STEP * a.min(b) || g.normal[i].dot(g.normal[j]) < EDGE_NORMAL_COS))
}

/// The pixels graded (true = kept), defined from the reference: a pixel is dropped when the
/// luminance of any of its 8 neighbours in `edges_of` differs from its own by more than
/// [`EDGE_LUMINANCE_STEP`] relative to their mean (+ ε) — shadow edges and the spot's cone edge
/// when `edges_of` is the reference's direct-light layer, which is noise-free under point and
/// spot lights, so the mask does not depend on the reference's rays —, when a neighbour lies
/// across a silhouette or crease ([`GeometryBuffer`]), and around each light's projection (a
/// peer may see its bulb); the dropped set then grows by one pixel, so a peer's sub-pixel
/// offsets and jitter do not reach across an edge.
pub fn edge_mask(
    edges_of: &[Vec3],
    geometry: Option<&GeometryBuffer>,
    width: u32,
    height: u32,
    lights: &[Vec2],
) -> Vec<bool> {
    let (w, h) = (width as i64, height as i64);
    let lum: Vec<f32> = edges_of.iter().map(|&c| luminance(c)).collect();
    let idx = |x: i64, y: i64| (y * w + x) as usize;
    let mut edge = vec![false; edges_of.len()];
    for y in 0..h {
        for x in 0..w {
            let i = idx(x, y);
            'n: for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= w || ny >= h {
                        continue;
                    }
                    let j = idx(nx, ny);
                    let (a, b) = (lum[i], lum[j]);
                    if (a - b).abs() > EDGE_LUMINANCE_STEP * (0.5 * (a + b) + EPSILON)
                        || geometry.is_some_and(|g| geometric_edge(g, i, j))
                    {
                        edge[i] = true;
                        break 'n;
                    }
                }
            }
        }
    }
    for l in lights {
        let (cx, cy) = (l.x.floor() as i64, l.y.floor() as i64);
        for y in cy - 2..=cy + 2 {
            for x in cx - 2..=cx + 2 {
                if (0..w).contains(&x) && (0..h).contains(&y) {
                    edge[idx(x, y)] = true;
                }
            }
        }
    }
    let mut keep = vec![true; edges_of.len()];
    for y in 0..h {
        for x in 0..w {
            if edge[idx(x, y)] {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (nx, ny) = (x + dx, y + dy);
                        if (0..w).contains(&nx) && (0..h).contains(&ny) {
                            keep[idx(nx, ny)] = false;
                        }
                    }
                }
            }
        }
    }
    keep
}

/// The raster positions of the world's point and spot lights (for [`edge_mask`]).
pub fn light_pixels(world: &World) -> Vec<Vec2> {
    use irrgrad::light::Light;
    world
        .lights
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Point { position, .. } | Light::Spot { position, .. } => world.camera.project(*position),
            _ => None,
        })
        .collect()
}

/// Mean over kept pixels of |Y(x) − Y(r)| / (Y(r) + ε) (ε = [`EPSILON`], as in
/// [`irrgrad_math::metrics`]).
pub fn luminance_mare(image: &[Vec3], reference: &[Vec3], keep: &[bool]) -> f64 {
    assert_eq!(image.len(), reference.len(), "images differ in size");
    let (mut sum, mut n) = (0.0f64, 0usize);
    for ((x, r), k) in image.iter().zip(reference).zip(keep) {
        if *k {
            let (x, r) = (luminance(*x) as f64, luminance(*r) as f64);
            sum += (x - r).abs() / (r.abs() + EPSILON as f64);
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Mean luminance of the kept pixels of `image` over that of `reference` (a units check:
/// 1 when a peer's light and materials match).
pub fn luminance_ratio(image: &[Vec3], reference: &[Vec3], keep: &[bool]) -> f64 {
    let sum = |v: &[Vec3]| v.iter().zip(keep).filter(|(_, k)| **k).map(|(c, _)| luminance(*c) as f64).sum::<f64>();
    sum(image) / sum(reference).max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A picture in new-style RLE: a run of 9 equal pixels and a literal of 3, per channel.
    fn rle_picture() -> Vec<u8> {
        let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=2\n\n-Y 1 +X 12\n".to_vec();
        b.extend([2, 2, 0, 12]);
        for c in 0..4u8 {
            let (run, lit) = if c == 3 { (129u8, [129u8, 130, 0]) } else { (128 + c, [128, 64, 1]) };
            b.extend([128 + 9, run, 3]);
            b.extend(lit);
        }
        b
    }

    #[test]
    fn reads_rle_and_flat_pictures() {
        let (w, h, p) = read_hdr(&rle_picture()).unwrap();
        assert_eq!((w, h, p.len()), (12, 1, 12));
        // (128.5) * 2^(129 - 136) / 2 = 0.501953
        assert!((p[0].x - 128.5 / 128.0 / 2.0).abs() < 1e-6, "{:?}", p[0]);
        assert!((p[0].z - 130.5 / 128.0 / 2.0).abs() < 1e-6);
        assert!((p[10].x - 64.5 / 64.0 / 2.0).abs() < 1e-6, "{:?}", p[10]);
        assert_eq!(p[11], Vec3::ZERO);
        let mut flat = b"#?RGBE\n\n-Y 2 +X 1\n".to_vec();
        flat.extend([128, 0, 0, 129, 0, 64, 0, 128]);
        let (_, _, p) = read_hdr(&flat).unwrap();
        assert!((p[0].x - 128.5 / 128.0).abs() < 1e-6 && (p[1].y - 64.5 / 256.0).abs() < 1e-6, "{p:?}");
        assert!(read_hdr(b"P6\n").is_err());
        let truncated = &rle_picture()[..60];
        assert!(read_hdr(truncated).is_err());
    }

    #[test]
    fn mask_drops_edges_and_keeps_flat_regions() {
        // 8x8: left half 1, right half 0.2 (a shadow edge between x = 3 and 4).
        let img: Vec<Vec3> = (0..64).map(|i| Vec3::splat(if i % 8 < 4 { 1.0 } else { 0.2 })).collect();
        let keep = edge_mask(&img, None, 8, 8, &[]);
        for y in 0..8 {
            let row: Vec<bool> = (0..8).map(|x| keep[y * 8 + x]).collect();
            assert_eq!(row, [true, true, false, false, false, false, true, true], "row {y}");
        }
        // A depth step alone (same luminance) also drops pixels; a light drops its block.
        let flat = vec![Vec3::ONE; 64];
        let depth: Vec<f32> = (0..64).map(|i| if i / 8 < 4 { 1.0 } else { 2.0 }).collect();
        let g = GeometryBuffer { depth, normal: vec![Vec3::Y; 64] };
        assert_eq!(edge_mask(&flat, Some(&g), 8, 8, &[]).iter().filter(|k| !**k).count(), 32);
        // A crease: same depth, normals 90 degrees apart.
        let normal = (0..64).map(|i| if i % 8 < 4 { Vec3::Y } else { Vec3::X }).collect();
        let g = GeometryBuffer { depth: vec![1.0; 64], normal };
        assert_eq!(edge_mask(&flat, Some(&g), 8, 8, &[]).iter().filter(|k| !**k).count(), 32);
        assert_eq!(edge_mask(&flat, None, 8, 8, &[]).iter().filter(|k| !**k).count(), 0);
        assert!(!edge_mask(&flat, None, 8, 8, &[Vec2::new(0.5, 0.5)])[3 * 8 + 3]);
        assert!(edge_mask(&flat, None, 8, 8, &[Vec2::new(0.5, 0.5)])[4 * 8 + 4]);
    }

    #[test]
    fn luminance_error_over_the_mask() {
        let r = vec![Vec3::splat(1.0), Vec3::splat(1.0)];
        let x = vec![Vec3::splat(1.1), Vec3::splat(5.0)];
        let e = luminance_mare(&x, &r, &[true, false]);
        assert!((e - 0.1 / 1.01).abs() < 1e-6, "{e}");
        assert!((luminance_ratio(&x, &r, &[true, false]) - 1.1).abs() < 1e-6);
        assert_eq!(stat_after("Radiosity samples calculated:   13487 (48 %)", "calculated:"), Some(13487));
    }
}
