//! Light-sampling rows: the Cornell box under the cache at 4 spp with its light's
//! `nsamples` against 64 spp and a converged image (and with 16× the light samples: the floor
//! that light sampling alone could reach), and direct light at 16 spp on many-light
//! scenes (the conference room, 32 lights, when `../shared/scenes` has it; `scenes/many-lights.pbrt`,
//! 69 small quads) with each light sampler against a 1024-spp image. References are rendered
//! once and kept under `target/bench-references/` (named by the scene's fingerprint).
use super::cache::cached_reference as cached;
use super::{fastest_in_turns, BenchError, Row};
use crate::app::build_world;
use irrgrad::film::Film;
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{self, Integrator, IntegratorKind, RenderOptions};
use irrgrad::light::{Light, LightSamplerKind};
use irrgrad::scene::{self, SceneDescription};
use irrgrad::world::World;
use irrgrad_math::metrics::{compare, ErrorMetrics};
use irrgrad_math::sampler::Sampler;
use irrgrad_math::settings::Choice;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Image sizes, sample counts and repeats of the light rows (small unless `bench --all`).
#[derive(Clone, Debug)]
pub struct LightsBench {
    pub cornell_size: u32,
    /// Camera samples of the Cornell box's arms (the light's nsamples multiply the first).
    pub cornell_spp: [u32; 2],
    pub cornell_reference_spp: u32,
    pub many_size: (u32, u32),
    pub many_spp: u32,
    pub many_reference_spp: u32,
    /// Timed runs of each arm (the best counts; every run makes the same image).
    pub repeats: u32,
    pub threads: usize,
    pub reference_dir: Option<PathBuf>,
}

impl LightsBench {
    pub fn new(quick: bool, threads: usize) -> LightsBench {
        let reference_dir = Some(crate::dirs::work("bench-references"));
        let full = LightsBench {
            cornell_size: 256,
            cornell_spp: [4, 64],
            cornell_reference_spp: 1024,
            many_size: (320, 240),
            many_spp: 16,
            many_reference_spp: 1024,
            repeats: 5,
            threads,
            reference_dir,
        };
        if quick {
            LightsBench {
                cornell_size: 64,
                cornell_reference_spp: 256,
                many_size: (80, 60),
                many_reference_spp: 256,
                repeats: 1,
                ..full
            }
        } else {
            full
        }
    }
}

/// The best time of `repeats` renders and the (identical) image.
fn timed(
    integrator: &dyn Integrator,
    world: &World,
    opts: &RenderOptions,
    repeats: u32,
) -> Result<(Film, f64), BenchError> {
    let best = fastest_in_turns(&[()], repeats, f64::INFINITY, |_| {
        let out = integrator.render(world, opts)?;
        Ok((out.seconds, out.film))
    })?;
    Ok(best.into_iter().map(|(s, film)| (film, s)).next().expect("one render"))
}

/// [`fastest_in_turns`] over arms that put the world in their state (`set`) before rendering
/// with `integrator`: each arm's image and best time.
fn timed_arms<A: Copy>(
    integrator: &dyn Integrator,
    world: &mut World,
    arms: &[A],
    mut set: impl FnMut(&mut World, A),
    opts: &RenderOptions,
    repeats: u32,
) -> Result<Vec<(Film, f64)>, BenchError> {
    let best = fastest_in_turns(arms, repeats, f64::INFINITY, |&arm| {
        set(world, arm);
        let out = integrator.render(world, opts)?;
        Ok((out.seconds, out.film))
    })?;
    Ok(best.into_iter().map(|(s, film)| (film, s)).collect())
}

/// Every area light's light samples set to `samples` (1: the renderer before `nsamples`).
fn set_light_samples(world: &mut World, samples: Option<u32>) -> Vec<u32> {
    world
        .lights
        .lights
        .iter_mut()
        .filter_map(|l| match l {
            Light::Area(a) => {
                let was = a.samples;
                a.samples = samples.unwrap_or(was);
                Some(was)
            }
            _ => None,
        })
        .collect()
}

fn row(scene: &str, metric: String, value: f64, unit: &'static str) -> Row {
    Row { scene: scene.to_string(), metric, value, unit }
}

fn error_rows(rows: &mut Vec<Row>, scene: &str, arm: &str, e: &ErrorMetrics, seconds: f64) {
    rows.push(row(scene, format!("{arm} MARE"), e.mean_abs_rel, "ratio"));
    rows.push(row(scene, format!("{arm} relMSE"), e.rel_mse, "ratio"));
    rows.push(row(scene, format!("{arm} time"), seconds, "s"));
}

/// The Cornell box under the cache: 4 spp with nsamples 1 (today) and with the light's own
/// nsamples, and 64 spp, against a path-traced image of the cache's transport (the mean of two
/// seeds, with its own estimated error as the first row).
pub fn cornell_rows(b: &LightsBench) -> Result<Vec<Row>, BenchError> {
    let path = crate::dirs::scene("cornell-box.pbrt");
    let desc = scene::load(&path)?;
    let size = b.cornell_size;
    let (_device, mut world) = build_world(&desc, "cornell-box.pbrt", size, size)?;
    let cache = integrator::create(IntegratorKind::IrradianceCache, &desc.integrator, &[])?.integrator;
    let bounces = cache.bounces();
    let opts = |spp: u32, seed: u32| RenderOptions {
        spp,
        threads: b.threads,
        sampler: Sampler { seed, ..Sampler::default() },
        ..Default::default()
    };
    // The reference is the mean of two path-traced halves (seeds 1 and 2): one 1024-spp image
    // alone is about half as noisy as the 64-spp arm it grades. The halves differ by twice the
    // noise of their mean, so MARE(half 1, half 2) / 2 estimates the reference's own error.
    let spp = b.cornell_reference_spp;
    let half = |seed: u32| {
        let tag = if seed == 1 { String::new() } else { format!("_seed{seed}") };
        let name = format!("lights_cornell{size}_path{spp}{tag}_b{bounces}_{:016x}.exr", world.scene_fingerprint);
        cached(b.reference_dir.as_deref(), &name, (size, size), || {
            Ok(PathIntegrator { max_bounces: bounces }.render(&world, &opts(spp, seed))?.film)
        })
    };
    let (first, second) = (half(1)?, half(2)?);
    let halves = compare(&first.pixels, &second.pixels, None);
    let reference =
        Film { pixels: first.pixels.iter().zip(&second.pixels).map(|(a, b)| (*a + *b) * 0.5).collect(), ..first };
    let scene = format!("cornell-box.pbrt {size}²");
    let nsamples = set_light_samples(&mut world, None).into_iter().max().unwrap_or(1);
    let mut rows = Vec::new();
    rows.push(row(&scene, format!("reference 2×{spp}spp MARE (estimated)"), halves.mean_abs_rel / 2.0, "ratio"));
    let [low, high] = b.cornell_spp;
    // The two 4-spp arms whose time ratio is the target take turns.
    let mut pair = timed_arms(
        cache.as_ref(),
        &mut world,
        &[1, nsamples],
        |w, n| {
            set_light_samples(w, Some(n));
        },
        &opts(low, 0),
        b.repeats,
    )?;
    let ((new, new_s), (today, today_s)) = (pair.remove(1), pair.remove(0));
    let today_e = compare(&today.pixels, &reference.pixels, None);
    error_rows(&mut rows, &scene, &format!("cache {low}spp, 1 light sample"), &today_e, today_s);
    let new_e = compare(&new.pixels, &reference.pixels, None);
    error_rows(&mut rows, &scene, &format!("cache {low}spp, nsamples {nsamples}"), &new_e, new_s);
    let (dense, dense_s) = timed(cache.as_ref(), &world, &opts(high, 0), 1)?;
    let dense_e = compare(&dense.pixels, &reference.pixels, None);
    error_rows(&mut rows, &scene, &format!("cache {high}spp, nsamples {nsamples}"), &dense_e, dense_s);
    // What light sampling alone could reach at this spp: 16× the light samples (the rest of the
    // error is the pixel's own sampling, the cache and the reference's noise).
    set_light_samples(&mut world, Some(16 * nsamples));
    let (floor, floor_s) = timed(cache.as_ref(), &world, &opts(low, 0), 1)?;
    let floor_e = compare(&floor.pixels, &reference.pixels, None);
    error_rows(&mut rows, &scene, &format!("cache {low}spp, nsamples {} (floor)", 16 * nsamples), &floor_e, floor_s);
    set_light_samples(&mut world, Some(nsamples));
    let arm = format!("{low}spp nsamples {nsamples}");
    rows.push(row(&scene, format!("{arm} / {high}spp MARE"), new_e.mean_abs_rel / dense_e.mean_abs_rel, "ratio"));
    rows.push(row(
        &scene,
        format!("{low}spp nsamples {} / {high}spp MARE", 16 * nsamples),
        floor_e.mean_abs_rel / dense_e.mean_abs_rel,
        "ratio",
    ));
    rows.push(row(&scene, format!("{arm} / 1 sample time"), new_s / today_s, "ratio"));
    // The rule "references quieter than what they grade", checked: well below 1.
    rows.push(row(
        &scene,
        format!("reference / {high}spp MARE"),
        halves.mean_abs_rel / 2.0 / dense_e.mean_abs_rel,
        "ratio",
    ));
    Ok(rows)
}

/// Direct light at `many_spp` with each light sampler against a `many_reference_spp` image
/// (light BVH, seed 1).
pub fn many_light_rows(b: &LightsBench, path: &Path, desc: &SceneDescription) -> Result<Vec<Row>, BenchError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let (w, h) = b.many_size;
    let (_device, mut world) = build_world(desc, &name, w, h)?;
    let direct = integrator::create(IntegratorKind::Direct, &desc.integrator, &[])?.integrator;
    let opts = |spp: u32, seed: u32| RenderOptions {
        spp,
        threads: b.threads,
        sampler: Sampler { seed, ..Sampler::default() },
        ..Default::default()
    };
    let stem = name.split('.').next().unwrap_or("scene");
    let file = format!("lights_{stem}{w}x{h}_direct{}_{:016x}.exr", b.many_reference_spp, world.scene_fingerprint);
    world.lights.set_kind(LightSamplerKind::Bvh);
    let reference = cached(b.reference_dir.as_deref(), &file, (w, h), || {
        Ok(direct.render(&world, &opts(b.many_reference_spp, 1))?.film)
    })?;
    let scene = format!("{name} {w}x{h}");
    let mut rows = Vec::new();
    let mut figures = Vec::new();
    // Power (today's sampler, the ratios' denominator), the two importance samplers and `all`,
    // taking turns; the default (`auto`: exhaustive below 10,000 lights) marked.
    let arms = [LightSamplerKind::Power, LightSamplerKind::Exhaustive, LightSamplerKind::Bvh, LightSamplerKind::All];
    world.lights.set_kind(LightSamplerKind::Auto);
    let default = world.lights.effective_kind();
    let renders =
        timed_arms(direct.as_ref(), &mut world, &arms, |w, k| w.lights.set_kind(k), &opts(b.many_spp, 0), b.repeats)?;
    for (kind, (film, seconds)) in arms.into_iter().zip(renders) {
        let e = compare(&film.pixels, &reference.pixels, None);
        let mark = if kind == default { " (auto)" } else { "" };
        error_rows(&mut rows, &scene, &format!("direct {}spp, {}{mark}", b.many_spp, kind.name()), &e, seconds);
        figures.push((e.rel_mse, seconds));
    }
    let (power_e, power_s) = figures[0];
    for (kind, (e, s)) in arms.iter().zip(&figures).skip(1).take(2) {
        rows.push(row(&scene, format!("{} / power relMSE", kind.name()), e / power_e, "ratio"));
        rows.push(row(&scene, format!("{} / power time", kind.name()), s / power_s, "ratio"));
    }
    Ok(rows)
}

/// `scenes/showcase.pbrt` (textured floor, mirror, glass, copper, plastic, 26 small lights):
/// the cache at 4 spp and the path tracer at 16 spp, with the cache's bounces, against a
/// path-traced image of `many_reference_spp` (seed 1).
pub fn showcase_rows(b: &LightsBench) -> Result<Vec<Row>, BenchError> {
    let path = crate::dirs::scene("showcase.pbrt");
    let desc = scene::load(&path)?;
    let (w, h) = (b.many_size.0 * 3 / 4, b.many_size.1 * 3 / 4);
    let (_device, world) = build_world(&desc, "showcase.pbrt", w, h)?;
    let cache = integrator::create(IntegratorKind::IrradianceCache, &desc.integrator, &[])?.integrator;
    let path_tracer = PathIntegrator { max_bounces: cache.bounces() };
    let opts = |spp: u32, seed: u32| RenderOptions {
        spp,
        threads: b.threads,
        sampler: Sampler { seed, ..Sampler::default() },
        ..Default::default()
    };
    let file = format!("showcase{w}x{h}_path{}_{:016x}.exr", b.many_reference_spp, world.scene_fingerprint);
    let reference = cached(b.reference_dir.as_deref(), &file, (w, h), || {
        Ok(path_tracer.render(&world, &opts(b.many_reference_spp, 1))?.film)
    })?;
    let scene = format!("showcase.pbrt {w}x{h}");
    let mut rows = Vec::new();
    let mut arm = |name: String, integrator: &dyn Integrator, spp: u32| -> Result<f64, BenchError> {
        let (film, seconds) = timed(integrator, &world, &opts(spp, 0), b.repeats)?;
        error_rows(&mut rows, &scene, &name, &compare(&film.pixels, &reference.pixels, None), seconds);
        Ok(seconds)
    };
    let cache_s = arm("cache 4spp".into(), cache.as_ref(), 4)?;
    let path_s = arm("path 16spp".into(), &path_tracer, 16)?;
    rows.push(row(&scene, "cache 4spp / path 16spp time".into(), cache_s / path_s, "ratio"));
    Ok(rows)
}

/// Every light row, and a note for each scene that is absent.
pub fn lights_bench(quick: bool, threads: usize) -> Result<(Vec<Row>, String), BenchError> {
    let b = LightsBench::new(quick, threads);
    let mut rows = cornell_rows(&b)?;
    rows.extend(showcase_rows(&b)?);
    let mut notes = String::new();
    for path in [
        crate::dirs::shared_scene("pbrt-v3-conference-room/conference_room.pbrt.gz"),
        crate::dirs::scene("many-lights.pbrt"),
    ] {
        if path.exists() {
            rows.extend(many_light_rows(&b, &path, &scene::load(&path)?)?);
        } else {
            let _ = writeln!(notes, "skipped (not found): {}", path.display());
        }
    }
    Ok((rows, notes))
}

/// `irrgrad bench --lights`: the light rows alone, as a table.
pub fn lights_table(quick: bool, threads: usize) -> Result<String, BenchError> {
    let threads = irrgrad::exec::thread_pool(threads).map(|p| p.current_num_threads()).unwrap_or(1);
    let (rows, notes) = lights_bench(quick, threads)?;
    Ok(format!(
        "irrgrad bench --lights ({threads} threads{})\n{}{notes}",
        if quick { ", quick" } else { "" },
        super::table(&rows)
    ))
}
