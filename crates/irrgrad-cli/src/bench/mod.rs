//! `irrgrad bench`: parse and BVH-build times, primary and incoherent ray throughput, and
//! path-tracer samples per second, printed as a table. Speed targets live here, never in tests.
pub mod cache;
pub mod defaults;
pub mod family;
pub mod gather;
pub mod lights;
pub mod loading;
pub mod many_lights;
pub mod mitsuba;
pub mod peers;
pub mod real_scenes;

use crate::app::{build_world, CommandError};
use glam::{Vec2, Vec3};
use irrgrad::embree::{Coherence, EmbreeError, Ray};
use irrgrad::exec::{thread_pool, ThreadError};
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, IntegratorError, RenderOptions, RenderOutput};
use irrgrad::scene;
use irrgrad::scene::SceneError;
use irrgrad::world::World;
use irrgrad::world::WorldError;
use irrgrad_math::metrics::compare;
use irrgrad_math::sampler::{uniform_sphere, Sampler, SamplerKind, Stream};
use irrgrad_math::settings::Choice;
use rayon::prelude::*;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Embree(#[from] EmbreeError),
    #[error(transparent)]
    World(#[from] WorldError),
    #[error(transparent)]
    Command(#[from] CommandError),
    #[error(transparent)]
    Integrator(#[from] IntegratorError),
    #[error(transparent)]
    Threads(#[from] ThreadError),
    #[error("benchmark: no {0}")]
    Missing(&'static str),
    #[error("benchmark: {0}")]
    Run(String),
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    /// Two arms that must agree do not (e.g. the same mesh loaded from two formats).
    #[error("benchmark: {0}")]
    Mismatch(String),
}

/// One row of the table.
pub struct Row {
    pub scene: String,
    pub metric: String,
    pub value: f64,
    pub unit: &'static str,
}

/// One figure a benchmark measured, before it is placed in a scene's rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    pub metric: String,
    pub value: f64,
    pub unit: &'static str,
}

impl Measurement {
    pub fn new(metric: impl Into<String>, value: f64, unit: &'static str) -> Measurement {
        Measurement { metric: metric.into(), value, unit }
    }

    /// The table row of this figure, measured on `scene`.
    pub fn in_scene(self, scene: &str) -> Row {
        Row { scene: scene.to_string(), metric: self.metric, value: self.value, unit: self.unit }
    }
}

/// The scenes benchmarked: the write-up scene (ours) and the conference room (shared/).
pub fn bench_scenes() -> Vec<PathBuf> {
    vec![crate::dirs::scene("writeup.pbrt"), conference_room_path()]
}

/// How a throughput row traces its rays. The first two trace the world's Embree scene alone
/// (a world of a few spheres tests them itself, so they are not in it: [`World::few_spheres`]);
/// the tracer sees the whole scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tracing {
    /// Bare `rtcIntersect1` calls ([`irrgrad::embree::Scene::count_hits_raw`]).
    RawEmbree,
    /// The safe wrapper, [`irrgrad::embree::Scene::intersect`].
    Wrapper,
    /// The integrators' path: the wrapper plus shading the hit ([`irrgrad::world::Tracer`]).
    Tracer,
}

/// Traces `count` rays made by `make_ray(i)` (made before the clock starts) on the pool, in
/// chunks; returns (Mrays/s, hits).
fn throughput(
    pool: &rayon::ThreadPool,
    world: &World,
    count: u64,
    coherence: Coherence,
    tracing: Tracing,
    make_ray: impl Fn(u64) -> Ray + Sync,
) -> (f64, u64) {
    const CHUNK: u64 = 4096;
    let rays: Vec<Ray> = pool.install(|| (0..count).into_par_iter().map(&make_ray).collect());
    let start = Instant::now();
    let hits: u64 = pool.install(|| {
        rays.par_chunks(CHUNK as usize)
            .map(|chunk| match tracing {
                Tracing::RawEmbree => world.embree_scene().count_hits_raw(chunk, coherence),
                Tracing::Wrapper => {
                    let scene = world.embree_scene();
                    chunk.iter().filter(|r| scene.intersect(r, coherence).is_some()).count() as u64
                }
                Tracing::Tracer => {
                    let mut tracer = world.tracer();
                    chunk.iter().filter(|r| tracer.intersect(r, coherence).is_some()).count() as u64
                }
            })
            .sum()
    });
    (count as f64 / start.elapsed().as_secs_f64() / 1e6, hits)
}

/// Measures one scene file.
pub fn bench_scene(path: &Path, quick: bool, threads: usize) -> Result<Vec<Row>, BenchError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let t0 = Instant::now();
    let desc = scene::load(path)?;
    measure(&name, "parse", t0.elapsed().as_secs_f64(), &desc, quick, threads)
}

/// Measures a procedural terrain of 2M triangles (200k with `quick`), made in memory.
pub fn bench_terrain(quick: bool, threads: usize) -> Result<Vec<Row>, BenchError> {
    let triangles = if quick { 200_000 } else { 2_000_000 };
    let t0 = Instant::now();
    let mesh = crate::procedural::terrain(triangles);
    let desc = scene::mesh_scene(Path::new("terrain"), mesh);
    measure(
        &format!("terrain {}k tris", triangles / 1000),
        "generate",
        t0.elapsed().as_secs_f64(),
        &desc,
        quick,
        threads,
    )
}

/// BVH build, ray throughput and path-tracer speed of a loaded scene; `load` names the first
/// row (how the description was made) and `load_seconds` is its time.
fn measure(
    name: &str,
    load: &str,
    load_seconds: f64,
    desc: &scene::SceneDescription,
    quick: bool,
    threads: usize,
) -> Result<Vec<Row>, BenchError> {
    let row = |metric: &str, value: f64, unit: &'static str| Row {
        scene: name.to_string(),
        metric: metric.into(),
        value,
        unit,
    };
    let parse = load_seconds;
    let (w, h) = if quick { (128, 128) } else { (512, 512) };
    let t1 = Instant::now();
    let (_device, world) = build_world(desc, name, w, h)?;
    let build = t1.elapsed().as_secs_f64();
    let pool = thread_pool(threads)?;

    let n = if quick { 200_000 } else { 2_000_000 };
    let cam = &world.camera;
    let (primary, _) = throughput(&pool, &world, n, Coherence::Coherent, Tracing::Tracer, |i| {
        let p = i % (w as u64 * h as u64);
        cam.ray(Vec2::new((p % w as u64) as f32 + 0.5, (p / w as u64) as f32 + 0.5))
    });
    // Origins uniform in the bounds, directions uniform on the sphere.
    let (lo, hi) = world.bounds;
    let random_ray = |i: u64| {
        let mut s = Stream::new(0xbe4c, i);
        let origin = lo + (hi - lo) * Vec3::new(s.next(), s.next(), s.next());
        Ray::new(origin, uniform_sphere(s.next2()))
    };
    let incoherent = |tracing| throughput(&pool, &world, n, Coherence::Incoherent, tracing, random_ray).0;
    let (raw, wrapper, incoherent) =
        (incoherent(Tracing::RawEmbree), incoherent(Tracing::Wrapper), incoherent(Tracing::Tracer));

    let opts = RenderOptions { spp: if quick { 4 } else { 16 }, threads, ..Default::default() };
    let (_small_device, small) = build_world(desc, name, w / 4, h / 4)?;
    let out = PathIntegrator { max_bounces: 1 }.render(&small, &opts)?;
    let samples = (w / 4) as f64 * (h / 4) as f64 * opts.spp as f64;

    Ok(vec![
        row(load, parse, "s"),
        row("BVH build", build, "s"),
        row(&format!("{load} + build"), parse + build, "s"),
        row("primary rays", primary, "Mrays/s"),
        row("incoherent rays, raw rtcIntersect1", raw, "Mrays/s"),
        row("incoherent rays, wrapper", wrapper, "Mrays/s"),
        row("wrapper / raw", wrapper / raw, "ratio"),
        row("incoherent rays", incoherent, "Mrays/s"),
        row("path tracer (1 bounce)", samples / out.seconds, "samples/s"),
        row("path tracer rays", out.rays as f64 / out.seconds / 1e6, "Mrays/s"),
    ])
}

/// What [`sampler_bench`] renders: the write-up scene at `size`², path tracer, one bounce.
#[derive(Clone, Copy, Debug)]
pub struct SamplerBench {
    pub size: u32,
    /// Samples per pixel of both arms (the independent arm also renders 4×).
    pub spp: u32,
    /// Samples per pixel of the Sobol reference (its own seed, so no arm shares its numbers).
    pub reference_spp: u32,
    pub threads: usize,
}

impl SamplerBench {
    pub fn new(quick: bool, threads: usize) -> SamplerBench {
        let (size, spp, reference_spp) = if quick { (32, 16, 1024) } else { (64, 64, 4096) };
        SamplerBench { size, spp, reference_spp, threads }
    }
}

/// Error at equal spp of the independent and Sobol samplers (and of independent at 4× spp,
/// which Sobol is meant to match): its measurements. The reference is kept in
/// `reference_dir` when given.
pub fn sampler_bench(b: &SamplerBench, reference_dir: Option<&Path>) -> Result<Vec<Measurement>, BenchError> {
    let desc = scene::load(&cache::writeup_path())?;
    let (_device, world) = build_world(&desc, "writeup.pbrt", b.size, b.size)?;
    let path = PathIntegrator { max_bounces: 1 };
    let render = |sampler: Sampler, spp: u32| {
        path.render(&world, &RenderOptions { spp, threads: b.threads, sampler, ..Default::default() })
    };
    let name = format!("writeup{}_path{}_b1_sobol_seed1.exr", b.size, b.reference_spp);
    let reference = cache::cached_reference(reference_dir, &name, (b.size, b.size), || {
        Ok(render(Sampler { seed: 1, ..Sampler::of(SamplerKind::Sobol) }, b.reference_spp)?.film)
    })?;
    let mut rows = Vec::new();
    for (kind, spp) in
        [(SamplerKind::Independent, b.spp), (SamplerKind::Sobol, b.spp), (SamplerKind::Independent, 4 * b.spp)]
    {
        let out = render(Sampler::of(kind), spp)?;
        let e = compare(&out.film.pixels, &reference.pixels, None);
        let arm = format!("sampler/{}_{spp}spp", kind.name());
        rows.push(Measurement::new(format!("{arm}_mare"), e.mean_abs_rel, "ratio"));
        rows.push(Measurement::new(format!("{arm}_rel_mse"), e.rel_mse, "ratio"));
    }
    Ok(rows)
}

/// Formats rows as a fixed-width table.
/// Each arm rendered by `render` (its seconds and output) `repeats` times, the arms taking
/// turns (arm 1, arm 2, …, arm 1, arm 2, …) so that a machine whose speed drifts slows every
/// arm alike and their ratios hold; each arm's fastest render is kept (every render of an arm
/// makes the same image). An arm whose first render took `long_s` or more is not repeated.
pub(crate) fn fastest_in_turns<A, R>(
    arms: &[A],
    repeats: u32,
    long_s: f64,
    mut render: impl FnMut(&A) -> Result<(f64, R), BenchError>,
) -> Result<Vec<(f64, R)>, BenchError> {
    let mut best = arms.iter().map(&mut render).collect::<Result<Vec<_>, _>>()?;
    for _ in 1..repeats {
        for (arm, slot) in arms.iter().zip(&mut best) {
            if slot.0 < long_s {
                let (t, out) = render(arm)?;
                if t < slot.0 {
                    *slot = (t, out);
                }
            }
        }
    }
    Ok(best)
}

/// Renders with `integrator` at `spp` and sampler seed `seed` (the defaults otherwise), timed.
pub(crate) fn timed_render(
    world: &World,
    integrator: &dyn Integrator,
    spp: u32,
    seed: u32,
    threads: usize,
) -> Result<(f64, RenderOutput), BenchError> {
    let sampler = Sampler { seed, ..Default::default() };
    let t0 = Instant::now();
    let out = integrator.render(world, &RenderOptions { spp, threads, sampler, ..Default::default() })?;
    Ok((t0.elapsed().as_secs_f64(), out))
}

/// The path tracer's time at error `e` from (spp, seconds, error) arms sorted by spp: log-log
/// interpolation of error against spp, time linear in spp; beyond the arms, extrapolated with
/// error ∝ spp^(−1/2). `None` without arms.
pub(crate) fn time_at_error(curve: &[(f64, f64, f64)], e: f64) -> Option<f64> {
    let &(s0, t0, e0) = curve.first()?;
    if e >= e0 {
        return Some(t0 * (e0 / e).powi(2));
    }
    for w in curve.windows(2) {
        let ((sa, ta, ea), (sb, tb, eb)) = (w[0], w[1]);
        if e <= ea && e >= eb {
            let f = if ea > eb { (ea.ln() - e.ln()) / (ea.ln() - eb.ln()) } else { 0.0 };
            let spp = (sa.ln() + f * (sb.ln() - sa.ln())).exp();
            return Some(ta + (tb - ta) * (spp - sa) / (sb - sa));
        }
    }
    let &(sl, tl, el) = curve.last()?;
    let spp = sl * (el / e).powi(2);
    let _ = s0;
    Some(tl * spp / sl)
}

pub fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    // Columns as wide as their longest entry (at least the old fixed widths).
    let scene_width = rows.iter().map(|r| r.scene.chars().count()).max().unwrap_or(0).max(28);
    let metric_width = rows.iter().map(|r| r.metric.chars().count()).max().unwrap_or(0).max(34);
    let _ = writeln!(s, "{:<scene_width$} {:<metric_width$} {:>14} unit", "scene", "metric", "value");
    for r in rows {
        // Small values (relMSE) in scientific notation: three decimals would print 0.001.
        let value = match r.value.abs() {
            v if v >= 1e4 => format!("{:.0}", r.value),
            v if v > 0.0 && v < 0.01 => format!("{:.3e}", r.value),
            _ => format!("{:.3}", r.value),
        };
        let _ = writeln!(s, "{:<scene_width$} {:<metric_width$} {:>14} {}", r.scene, r.metric, value, r.unit);
    }
    s
}

/// The real scene of the pixel-selection rows: many lights, thin and small objects.
pub fn conference_room_path() -> PathBuf {
    crate::dirs::shared_scene("pbrt-v3-conference-room/conference_room.pbrt.gz")
}

/// Pixel selection on and off on the conference room (psr, the cache's defaults otherwise):
/// rows under `pixel_selection/…` and a Markdown table, or a note when the scene is absent.
fn conference_room_selection(
    quick: bool,
    ic: &cache::BenchSettings,
    rows: &mut Vec<Row>,
) -> Result<String, BenchError> {
    let path = conference_room_path();
    if !path.exists() {
        return Ok(format!("\nskipped (not found): {} (pixel selection rows)\n", path.display()));
    }
    let b = cache::BenchSettings {
        scene: path,
        size: if quick { 64 } else { 256 },
        cache: irrgrad::cache::CacheSettings { order: irrgrad::cache::order::OrderKind::Psr, ..ic.cache.clone() },
        ..ic.clone()
    };
    let results = cache::pixel_selection_bench(&b)?;
    let scene = format!("conference_room {}²", b.size);
    rows.extend(cache::ablation_rows(&results).into_iter().map(|m| m.in_scene(&scene)));
    Ok(format!("\nPixel selection, {scene}:\n\n{}", cache::ablation_markdown(&results, b.threads)))
}

/// Runs every benchmark and returns the table. Scenes that are absent are noted and skipped.
/// `reference_rays` overrides the peer table's reference rays.
pub fn run(quick: bool, threads: usize, reference_rays: Option<u32>) -> Result<String, BenchError> {
    let mut rows = Vec::new();
    let mut notes = String::new();
    let mut progress = Progress::new(12);
    progress.section("scenes: parse, BVH build, rays, path-tracer samples");
    for path in bench_scenes() {
        if path.exists() {
            rows.extend(bench_scene(&path, quick, threads)?);
        } else {
            let _ = writeln!(notes, "skipped (not found): {}", path.display());
        }
    }
    progress.section("procedural terrain");
    rows.extend(bench_terrain(quick, threads)?);
    progress.section("real scenes: dragon, terrain, dense instances");
    let (real, real_notes) = real_scenes::rows(quick, threads)?;
    rows.extend(real);
    notes.push_str(&real_notes);
    let threads = thread_pool(threads).map(|p| p.current_num_threads()).unwrap_or(1);
    progress.section("light sampling");
    let (light_rows, light_notes) = lights::lights_bench(quick, threads)?;
    rows.extend(light_rows);
    notes.push_str(&light_notes);
    let references = crate::dirs::work("bench-references");

    // Samplers at equal spp on the write-up scene (path tracer, one bounce).
    progress.section("samplers");
    let sb = SamplerBench::new(quick, threads);
    let sampler_rows = sampler_bench(&sb, Some(&references))?;
    let scene = format!("writeup.pbrt {}²", sb.size);
    rows.extend(sampler_rows.into_iter().map(|m| m.in_scene(&scene)));

    // Irradiance cache on the write-up scene: one scanline render and the fill orders (1 vs
    // `threads` threads, indirect error, snapshot overhead).
    // References are kept under target/bench-references/.
    let mut ic = if quick { cache::BenchSettings::quick() } else { cache::BenchSettings::default() };
    ic.threads = threads;
    ic.reference_dir = Some(references);
    progress.section("irradiance cache");
    let ic_rows = cache::irradiance_cache_bench(&ic)?;
    progress.section("gather rays: irrgrad and bare Embree calls");
    let ic_rows = ic_rows.into_iter().chain(gather::gather_rays_bench(&ic)?);
    progress.section("fill orders");
    ic.repeats = if quick { 1 } else { 2 };
    let (orders, overhead) = cache::orders_bench(&ic)?;
    let order_rows = cache::orders_rows(&orders, &overhead, threads);
    // Ablation: adaptive gathers and the gradient-limit floor on/off, psr order.
    progress.section("ablations: adaptive gathers, gradient-limit floor");
    let ablation = cache::ablation_bench(&ic, irrgrad::cache::order::OrderKind::Psr, cache::ABLATION_ADAPTIVE_RAYS)?;
    let order_rows = order_rows.into_iter().chain(cache::ablation_rows(&ablation));
    // Ablation of the error control (Ward vs Hessian), psr order.
    let psr = irrgrad::cache::CacheSettings { order: irrgrad::cache::order::OrderKind::Psr, ..ic.cache.clone() };
    let ec = cache::BenchSettings { cache: psr, ..ic.clone() };
    progress.section("error control: Ward and Hessian");
    let ec_rows = cache::error_control_rows(&cache::error_control_bench(&ec)?);
    let scene = format!("writeup.pbrt {}²", ic.size);
    rows.extend(ic_rows.into_iter().chain(order_rows).chain(ec_rows).map(|m| m.in_scene(&scene)));
    notes.push('\n');
    notes.push_str(&cache::orders_markdown(&orders, threads));
    notes.push('\n');
    notes.push_str(&cache::ablation_markdown(&ablation, threads));
    progress.section("conference room: pixel selection");
    notes.push_str(&conference_room_selection(quick, &ic, &mut rows)?);
    notes.push('\n');
    progress.section("peers: POV-Ray and Radiance");
    notes.push_str(&peer_table(quick, threads, reference_rays)?);
    progress.done();
    Ok(format!("irrgrad bench ({} threads{})\n{}{}", threads, if quick { ", quick" } else { "" }, table(&rows), notes))
}

/// One line on stderr as each section of the bench starts, with the time so far, so a run of
/// minutes shows where it is.
struct Progress {
    start: std::time::Instant,
    sections: usize,
    at: usize,
}

impl Progress {
    fn new(sections: usize) -> Progress {
        Progress { start: std::time::Instant::now(), sections, at: 0 }
    }
    fn section(&mut self, name: &str) {
        self.at += 1;
        let elapsed = self.start.elapsed().as_secs_f64();
        irrgrad::outfile::warn(&format!("bench [{}/{}] {name} ({elapsed:.0} s so far)", self.at, self.sections));
    }
    fn done(&self) {
        irrgrad::outfile::warn(&format!("bench: done in {:.0} s", self.start.elapsed().as_secs_f64()));
    }
}

/// The settings of the peer table: the cache benchmark's (512², or 128² with `quick`), a
/// 4096-ray reference at 512² (about 0.3× the orders' error, which it inflates by ~5 %; a
/// 16384-ray one, below a tenth, takes an hour on 2 busy cores) and 16384 rays with `quick`,
/// kept under `target/bench-references/`.
fn peer_settings(quick: bool, threads: usize, reference_rays: Option<u32>) -> cache::BenchSettings {
    let mut b = if quick { cache::BenchSettings::quick() } else { cache::BenchSettings::default() };
    b.threads = threads;
    b.reference_paths = reference_rays.unwrap_or(if quick { 16384 } else { 4096 });
    b.reference_dir = Some(crate::dirs::work("bench-references"));
    b
}

/// The peer table ([`peers::peers_bench`]) as Markdown; `reference_rays` overrides the
/// reference's rays per camera sample.
pub fn peer_table(quick: bool, threads: usize, reference_rays: Option<u32>) -> Result<String, BenchError> {
    let threads = thread_pool(threads).map(|p| p.current_num_threads()).unwrap_or(1);
    let settings = peer_settings(quick, threads, reference_rays);
    let room = peers::peers_bench(&settings, &peers::default_work_dir())?;
    let cornell = peers::cornell_bench(&settings, &peers::default_work_dir())?;
    Ok(peers::markdown(&room) + "\n" + &peers::markdown(&cornell) + &mitsuba::mitsuba_table(quick))
}
