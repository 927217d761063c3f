//! The real-scene benchmarks: the Stanford dragon under the cache against a path-traced
//! image, the 10M-triangle terrain end to end (time and peak RSS, as a child `irrgrad render`),
//! a dense instanced scene (dragons on a floor, built here in code so that nothing in
//! `scenes/` depends on `../shared`) and the write-up scene at equal error. Rows whose inputs
//! are missing are skipped with a note.
use super::{fastest_in_turns, time_at_error, BenchError, Row};
use crate::app::build_world;
use irrgrad::cache::CacheSettings;
use irrgrad::integrator::irradiance_cache::{CacheStats, IrradianceCacheIntegrator};
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions, RenderOutput};
use irrgrad::scene::{self, Geometry, SceneDescription};
use irrgrad::world::World;
use irrgrad_math::metrics::compare;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The shared Stanford dragon (871k triangles, no normals).
pub fn dragon_path() -> PathBuf {
    crate::dirs::shared_scene("stanford-dragon/dragon_vrip.ply.gz")
}

/// Every real-scene row, and notes for those skipped.
pub fn rows(quick: bool, threads: usize) -> Result<(Vec<Row>, String), BenchError> {
    let (mut rows, mut notes) = (Vec::new(), String::new());
    let dragon = dragon_path();
    if dragon.exists() {
        rows.extend(dragon_rows(&dragon, quick, threads)?);
        rows.extend(dense_rows(&dragon, quick, threads)?);
    } else {
        let _ = writeln!(notes, "skipped (not found): {} (dragon and dense-instances rows)", dragon.display());
    }
    rows.extend(writeup_rows(quick, threads)?);
    match terrain_rows(quick, threads) {
        Ok(r) => rows.extend(r),
        Err(e) => {
            let _ = writeln!(notes, "skipped terrain end-to-end row: {e}");
        }
    }
    Ok((rows, notes))
}

fn row(scene: &str, metric: &str, value: f64, unit: &'static str) -> Row {
    Row { scene: scene.into(), metric: metric.into(), value, unit }
}

/// Renders with `integrator`, timed.
fn timed(
    world: &World,
    integrator: &dyn Integrator,
    spp: u32,
    threads: usize,
) -> Result<(f64, RenderOutput), BenchError> {
    super::timed_render(world, integrator, spp, 0, threads)
}

/// The cache's figures of a render, as rows: hit rate, spacing-bound share, records per pixel,
/// the share of records gathered with fewer rays (§3.9) and the gather rays per record.
fn cache_rows(name: &str, st: &CacheStats, rows: &mut Vec<Row>) {
    rows.push(row(name, "cache lookup_hit_rate", st.lookup_hit_rate, "ratio"));
    rows.push(row(name, "cache bounded_lookup_rate", st.bounded_lookup_rate, "ratio"));
    rows.push(row(name, "cache records", st.records as f64, "records"));
    rows.push(row(name, "cache records_per_pixel", st.records_per_pixel, "ratio"));
    let records = st.records_created.max(1) as f64;
    rows.push(row(
        name,
        "cache footprint-reduced records share",
        st.footprint_reduced_records as f64 / records,
        "ratio",
    ));
    rows.push(row(name, "cache gather rays per record", st.gather_rays as f64 / records, "rays"));
    let samples = st.lookups.max(1) as f64;
    rows.push(row(name, "cache fallback share of lookups", st.fallback_samples as f64 / samples, "ratio"));
}

/// The cache arms of the dragon and dense rows, as settings: the defaults, the fallback to
/// bounce rays off (§3.10), the full gather everywhere (§3.9 and §3.10 off) and the spacing
/// bound off (§3.8).
fn arms(cache: &CacheSettings) -> [(&'static str, CacheSettings); 4] {
    let with = |spacing_bound, footprint_rays, fallback_rays| CacheSettings {
        spacing_bound,
        footprint_rays,
        fallback_rays,
        ..cache.clone()
    };
    let (k, n, f) = (cache.spacing_bound, cache.footprint_rays, cache.fallback_rays);
    [
        ("cache", with(k, n, f)),
        ("cache no-fallback", with(k, n, 0)),
        ("cache full-rays", with(k, 0, 0)),
        ("cache no-bound", with(0, n, f)),
    ]
}

/// Dragon, 256² (64² quick), 4 spp: cache (and the cache without the spacing bound) against a
/// 256-spp path-traced render (64 quick), same bounces. Targets: hit rate ≥ 0.9, records ≤ 8 %
/// of pixels, time ≤ 1/4 of the path tracer's, MARE ≤ 0.03.
fn dragon_rows(path: &Path, quick: bool, threads: usize) -> Result<Vec<Row>, BenchError> {
    let (size, spp, reference_spp) = if quick { (64, 4, 64) } else { (256, 4, 256) };
    let desc = scene::load(path)?;
    let (_device, world) = build_world(&desc, "dragon", size, size)?;
    let cache = CacheSettings::default();
    let name = format!("dragon {size}² {spp} spp");
    let (t_path, reference) = timed(&world, &PathIntegrator { max_bounces: cache.bounces }, reference_spp, threads)?;
    let mut rows = vec![row(&name, &format!("path {reference_spp} spp seconds"), t_path, "s")];
    for (arm, settings) in arms(&cache) {
        let ic = IrradianceCacheIntegrator::new(settings);
        let t0 = Instant::now();
        let out = ic.render_with_stats(&world, &RenderOptions { spp, threads, ..Default::default() })?;
        let t = t0.elapsed().as_secs_f64();
        let e = compare(&out.film.pixels, &reference.film.pixels, None);
        rows.push(row(&name, &format!("{arm} seconds"), t, "s"));
        rows.push(row(&name, &format!("{arm} time / path {reference_spp} spp"), t / t_path, "ratio"));
        rows.push(row(&name, &format!("{arm} mare vs path {reference_spp}"), e.mean_abs_rel, "ratio"));
        if arm == "cache" {
            cache_rows(&name, &out.stats, &mut rows);
        }
    }
    Ok(rows)
}

/// `count` instances of the mesh in `path` on a floor, seen from above at an angle: the
/// benchmark's dense scene (4,000 dragons, 3.5 billion instanced triangles), made in code.
pub fn dense_scene(path: &Path, count: usize) -> Result<SceneDescription, BenchError> {
    let mut object = scene::load(path)?;
    let Some(shape) = object.shapes.pop() else { return Err(BenchError::Missing("the dragon's mesh")) };
    if !matches!(shape.geometry, Geometry::Triangles(_)) {
        return Err(BenchError::Missing("a triangle mesh"));
    }
    let desc = super::family::instances_on_floor(shape, count, 1.3);
    Ok(SceneDescription { source: path.to_path_buf(), materials: object.materials, ..desc })
}

/// Dense instances, 256² (64² and 100 dragons quick), cache at 4 spp against the path tracer
/// at 4, 16 and 64 spp, errors against a 256-spp path-traced image. "Equal error": the path
/// tracer's time at the cache's MARE, interpolated in log(spp) between the two arms around it.
/// Target: cache time / path time at equal error ≤ 1.
fn dense_rows(path: &Path, quick: bool, threads: usize) -> Result<Vec<Row>, BenchError> {
    let (size, count, spps, reference_spp) =
        if quick { (64, 100, vec![4, 16], 64) } else { (256, 4000, vec![4, 16, 64], 256) };
    let desc = dense_scene(path, count)?;
    let (_device, world) = build_world(&desc, "dense", size, size)?;
    let cache = CacheSettings::default();
    let name = format!("dense {count} dragons {size}²");
    equal_error_rows(&name, &world, &arms(&cache), &spps, reference_spp, threads)
}

/// The write-up scene (`scenes/writeup.pbrt`), 128² (64² quick): the cache at 4 spp against the
/// path tracer at 4, 16 and 64 spp (4 and 16 quick), errors against a 1024-spp path-traced image
/// (256 quick), as [`dense_rows`]. The other half of the bounded-cost goal, checkable here: the
/// cache never more than 1.2× slower than the path tracer at equal error. The reference's own
/// noise (MARE ≈ 0.05 at 1024 spp, the sphere being lit only indirectly) is in every error.
fn writeup_rows(quick: bool, threads: usize) -> Result<Vec<Row>, BenchError> {
    let (size, spps, reference_spp) = if quick { (64, vec![4, 16], 256) } else { (128, vec![4, 16, 64], 1024) };
    let desc = scene::load(&super::cache::writeup_path())?;
    let (_device, world) = build_world(&desc, "writeup.pbrt", size, size)?;
    let cache = CacheSettings::default();
    let name = format!("writeup {size}²");
    equal_error_rows(&name, &world, &[("cache", cache)], &spps, reference_spp, threads)
}

/// The rows of [`dense_rows`] and [`writeup_rows`]: a `reference_spp` path-traced image, the
/// path tracer at `spps` (time and MARE), and each cache arm at 4 spp with its time over the
/// path tracer's at equal MARE ([`time_at_error`]); the cache's stats for the first arm.
fn equal_error_rows(
    name: &str,
    world: &World,
    cache_arms: &[(&'static str, CacheSettings)],
    spps: &[u32],
    reference_spp: u32,
    threads: usize,
) -> Result<Vec<Row>, BenchError> {
    let bounces = cache_arms.first().map_or(1, |a| a.1.bounces);
    let pt = PathIntegrator { max_bounces: bounces };
    let (t_ref, reference) = timed(world, &pt, reference_spp, threads)?;
    let mut rows = vec![row(name, &format!("path {reference_spp} spp seconds"), t_ref, "s")];
    let caches: Vec<IrradianceCacheIntegrator> =
        cache_arms.iter().map(|(_, settings)| IrradianceCacheIntegrator::new(settings.clone())).collect();
    // The path tracer at each spp, then each cache arm at 4 spp (with its figures typed).
    let mut arms: Vec<(Option<&IrradianceCacheIntegrator>, u32)> = spps.iter().map(|&spp| (None, spp)).collect();
    arms.extend(caches.iter().map(|ic| (Some(ic), 4)));
    let renders = fastest_in_turns(&arms, SHORT_REPEATS, SHORT_S, |&(cache, spp)| match cache {
        None => timed(world, &pt, spp, threads).map(|(t, out)| (t, (out, None))),
        Some(ic) => {
            let t0 = Instant::now();
            let r = ic.render_with_stats(world, &RenderOptions { spp, threads, ..Default::default() })?;
            Ok((t0.elapsed().as_secs_f64(), (r.output, Some(r.stats))))
        }
    });
    let mut renders = renders?.into_iter();
    let mut curve = Vec::new();
    for (&spp, (t, (out, _))) in spps.iter().zip(renders.by_ref()) {
        let e = compare(&out.film.pixels, &reference.film.pixels, None).mean_abs_rel;
        rows.push(row(name, &format!("path {spp} spp seconds"), t, "s"));
        rows.push(row(name, &format!("path {spp} spp mare"), e, "ratio"));
        curve.push((spp as f64, t, e));
    }
    for (k, ((arm, _), (t, (out, stats)))) in cache_arms.iter().zip(renders).enumerate() {
        let e = compare(&out.film.pixels, &reference.film.pixels, None).mean_abs_rel;
        rows.push(row(name, &format!("{arm} 4 spp seconds"), t, "s"));
        rows.push(row(name, &format!("{arm} 4 spp mare"), e, "ratio"));
        if let Some(t_equal) = time_at_error(&curve, e) {
            rows.push(row(name, &format!("{arm} time / path time at equal mare"), t / t_equal, "ratio"));
        }
        if let (0, Some(stats)) = (k, &stats) {
            cache_rows(name, stats, &mut rows);
        }
    }
    Ok(rows)
}

/// Arms that render in under this many seconds are timed [`SHORT_REPEATS`] times, in turns.
const SHORT_S: f64 = 2.0;
const SHORT_REPEATS: u32 = 3;

/// The terrain end to end as a user runs it: `irrgrad generate` then `irrgrad render` of the
/// PLY (cache, 512², 4 spp; 200k triangles at 128² quick) in a child process, timed, with its
/// peak RSS (VmHWM, polled). Targets: ≤ 20 s, RSS ≤ 1.43 GB.
fn terrain_rows(quick: bool, threads: usize) -> Result<Vec<Row>, String> {
    let (triangles, size) = if quick { (200_000usize, 128) } else { (10_000_000, 512) };
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let dir = std::env::temp_dir().join(format!("irrgrad-bench-terrain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let result = terrain_render(&exe, &dir, triangles, size, threads);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// [`terrain_rows`] in the folder `dir`.
fn terrain_render(exe: &Path, dir: &Path, triangles: usize, size: u32, threads: usize) -> Result<Vec<Row>, String> {
    let ply = dir.join("terrain.ply");
    crate::procedural::write_ply(&crate::procedural::terrain(triangles), &ply).map_err(|e| e.to_string())?;
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("render").arg(&ply).args(["--integrator", "irradiancecache", "--spp", "4", "-q"]);
    cmd.args(["--resolution", &format!("{size}x{size}")]).arg("-o").arg(dir.join("t.exr"));
    if threads > 0 {
        cmd.args(["--threads", &threads.to_string()]);
    }
    let t0 = Instant::now();
    let mut child = cmd.spawn().map_err(|e| e.to_string())?;
    let status = format!("/proc/{}/status", child.id());
    let mut peak_kb = 0u64;
    let code = loop {
        if let Ok(text) = std::fs::read_to_string(&status) {
            if let Some(kb) = text.lines().find_map(|l| l.strip_prefix("VmHWM:")) {
                peak_kb = peak_kb.max(kb.trim().trim_end_matches("kB").trim().parse().unwrap_or(0));
            }
        }
        if let Some(code) = child.try_wait().map_err(|e| e.to_string())? {
            break code;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let seconds = t0.elapsed().as_secs_f64();
    if !code.success() {
        return Err(format!("irrgrad render of the terrain failed ({code})"));
    }
    let name = format!("terrain {}k tris {size}²", triangles / 1000);
    Ok(vec![
        row(&name, "cache 4 spp end-to-end seconds", seconds, "s"),
        row(&name, "peak RSS (VmHWM)", peak_kb as f64 * 1024.0 / 1e9, "GB"),
    ])
}

/// Only the real-scene rows, as a table (`irrgrad bench --real-scenes`).
pub fn table(quick: bool, threads: usize) -> Result<String, BenchError> {
    let (rows, notes) = rows(quick, threads)?;
    Ok(format!("{}{}", super::table(&rows), notes))
}
