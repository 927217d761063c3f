//! The irradiance-cache benchmarks on the write-up scene (`scenes/writeup.pbrt`): the figures
//! of one cache render ([`irradiance_cache_bench`]) and the fill-order comparison
//! ([`orders_bench`]: time at 1 and 2 threads, records, indirect-buffer error, one-sidedness, and
//! the cost of the snapshot/merge scheme against an unsynchronised shared cache). Errors use
//! [`irrgrad_math::metrics::compare`] (per channel; the scene is grey, so it equals luminance there).
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::{BenchError, Measurement};
use glam::Vec3;
use irrgrad::cache::order::{OrderKind, PrepassOrder};
use irrgrad::cache::{CacheSettings, ErrorControl};
use irrgrad::embree::Device;
use irrgrad::film::Film;
use irrgrad::integrator::brute_force::BruteForceIntegrator;
use irrgrad::integrator::irradiance_cache::{CacheRender, CacheStats, IrradianceCacheIntegrator};
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions, RenderOutput};
use irrgrad::world::World;
use irrgrad_math::metrics::{compare, ErrorMetrics};
use irrgrad_math::sampler::Sampler;
use irrgrad_math::settings::Choice;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `scenes/writeup.pbrt`: the write-up's box, grey sphere, blocker and spot light.
pub fn writeup_path() -> PathBuf {
    crate::dirs::scene("writeup.pbrt")
}

/// What the irradiance-cache benchmarks render.
#[derive(Clone, Debug)]
pub struct BenchSettings {
    /// The scene. Default the write-up scene ([`writeup_path`]).
    pub scene: PathBuf,
    /// Image side in pixels (square). Default 512.
    pub size: u32,
    /// Cache settings (default: `CacheSettings::default()`: 512 gather rays, a = 0.1, 1 bounce).
    pub cache: irrgrad::cache::CacheSettings,
    /// Camera samples per pixel of the cache render. Default 1.
    pub spp: u32,
    /// Worker threads. Default 2.
    pub threads: usize,
    /// Timed repetitions; the fastest is reported. Default 3.
    pub repeats: u32,
    /// Bounce rays per camera sample of the same-sample path-traced reference. Default 1024.
    pub reference_paths: u32,
    /// Samples per pixel of the plain path-traced reference (`IntegratorKind::Path`); 0 = skip.
    /// Default 0.
    pub path_spp: u32,
    /// Folder where references are kept as EXR between runs (`None`: render every time).
    pub reference_dir: Option<PathBuf>,
}

impl Default for BenchSettings {
    fn default() -> Self {
        BenchSettings {
            scene: writeup_path(),
            size: 512,
            cache: Default::default(),
            spp: 1,
            threads: 2,
            repeats: 3,
            reference_paths: 1024,
            path_spp: 0,
            reference_dir: None,
        }
    }
}

impl BenchSettings {
    /// A quick check: 128², 256 reference paths, one timed run.
    pub fn quick() -> BenchSettings {
        BenchSettings { size: 128, repeats: 1, reference_paths: 256, ..Default::default() }
    }

    pub(super) fn world(&self, device: &Device) -> Result<World, BenchError> {
        let desc = irrgrad::scene::load(&self.scene)?;
        Ok(World::build(device, &desc, self.size, self.size)?)
    }

    /// The cache in `order` and the render options (AOVs on) at `threads` threads.
    fn cache_render(&self, order: OrderKind, threads: usize) -> (IrradianceCacheIntegrator, RenderOptions) {
        let cache = IrradianceCacheIntegrator::new(CacheSettings { order, ..self.cache.clone() });
        (cache, RenderOptions { spp: self.spp, threads, aov: true, ..Default::default() })
    }

    /// The same-sample reference (image, indirect buffer), from `reference_dir` when there.
    pub fn same_sample(&self, world: &World) -> Result<(Vec<Vec3>, Vec<Vec3>), BenchError> {
        // Same camera samples: the sampler is part of the name.
        let sampler = Sampler::default().kind.name();
        let name = self.scene.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let name = name.split('.').next().unwrap_or("scene");
        let stem =
            format!("{name}{}_same{}x{}_b{}_{sampler}", self.size, self.spp, self.reference_paths, self.cache.bounces);
        let mut rendered = None;
        let mut get = |which: &str| {
            cached_reference(
                self.reference_dir.as_deref(),
                &format!("{stem}_{which}.exr"),
                (self.size, self.size),
                || {
                    if rendered.is_none() {
                        let reference =
                            BruteForceIntegrator { rays: self.reference_paths, bounces: self.cache.bounces, batch: 0 };
                        let opts =
                            RenderOptions { spp: self.spp, threads: self.threads, aov: true, ..Default::default() };
                        rendered = Some(reference.render(world, &opts)?.film);
                    }
                    let film = rendered.as_ref().ok_or(BenchError::Missing("the reference"))?;
                    let pixels = if which == "image" {
                        film.pixels.clone()
                    } else {
                        film.rgb_layer(which).ok_or(BenchError::Missing("the reference's indirect layer"))?.to_vec()
                    };
                    Ok(Film::from_pixels(self.size, self.size, pixels))
                },
            )
        };
        Ok((get("image")?.pixels, get("indirect")?.pixels))
    }
}

/// Renders with `render` unless `dir/name` holds an EXR of `size` (width, height).
pub(super) fn cached_reference(
    dir: Option<&Path>,
    name: &str,
    size: (u32, u32),
    render: impl FnOnce() -> Result<Film, BenchError>,
) -> Result<Film, BenchError> {
    let path = dir.map(|d| d.join(name));
    if let Some(f) = path.as_deref().and_then(|p| Film::read_exr(p).ok()).filter(|f| (f.width, f.height) == size) {
        return Ok(f);
    }
    let film = render()?;
    if let Some(p) = &path {
        if let Some(d) = p.parent() {
            let _ = std::fs::create_dir_all(d);
        }
        let _ = film.write_exr(p);
    }
    Ok(film)
}

/// The fastest of `repeats` renders: (wall seconds of the render call, its output).
fn timed(
    world: &World,
    (integrator, opts): &(IrradianceCacheIntegrator, RenderOptions),
    repeats: u32,
) -> Result<(f64, CacheRender), BenchError> {
    let mut best: Option<(f64, CacheRender)> = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        let out = integrator.render_with_stats(world, opts)?;
        let t = t0.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|(bt, _)| t < *bt) {
            best = Some((t, out));
        }
    }
    best.ok_or(BenchError::Missing("a render"))
}

/// The cache's stats of a cache render.
fn cache_stats(out: &CacheRender) -> Result<&CacheStats, BenchError> {
    Ok(&out.stats)
}

/// The indirect buffer (ρ/π·E) of a render made with AOVs.
fn indirect_of(out: &RenderOutput) -> Result<&[Vec3], BenchError> {
    out.film.rgb_layer("indirect").ok_or(BenchError::Missing("the indirect layer"))
}

/// The cache benchmark: times one cache render (fastest of `repeats`, order of `b.cache`) and
/// compares it with path-traced references. Rows: `ic/total_seconds` (render call, wall; target
/// ≤ 1 s at 512²), the cache's stats (records, gather rays and throughput — target ≥ 3 Mrays/s —,
/// lookups), and `mare` = mean |x − r|/(r + 0.01) (target ≤ 0.05), `rel_mse`, `rmse` of the
/// image against the same-sample reference (isolates the cache: same camera samples, same direct
/// light) and, with `path_spp` > 0, against `IntegratorKind::Path` (`*_vs_path`: also counts
/// the pixel-filter difference of 1 spp against many).
pub fn irradiance_cache_bench(b: &BenchSettings) -> Result<Vec<Measurement>, BenchError> {
    let device = Device::new("")?;
    let world = b.world(&device)?;
    let (total, ic) = timed(&world, &b.cache_render(b.cache.order, b.threads), b.repeats)?;
    let (same, _) = b.same_sample(&world)?;
    let err = compare(&ic.film.pixels, &same, None);
    let st = cache_stats(&ic)?;
    let row = |n: &str, v: f64, u: &'static str| Measurement::new(format!("ic/{n}"), v, u);
    let mut rows = vec![
        row("total_seconds", total, "s"),
        row("records", st.records as f64, "records"),
        row("gather_rays", st.gather_rays as f64, "rays"),
        row("gather_seconds", st.gather_seconds, "s"),
        row("gather_throughput", st.gather_mrays_per_second, "Mrays/s"),
        row("all_rays_throughput", ic.rays as f64 / ic.seconds / 1e6, "Mrays/s"),
        row("lookups", st.lookups as f64, "lookups"),
        row("lookup_hit_rate", st.lookup_hit_rate, "ratio"),
        row("lookup_seconds", st.lookup_seconds, "s"),
        row("camera_seconds", st.camera_seconds, "s"),
        row("mare", err.mean_abs_rel, "ratio"),
        row("rel_mse", err.rel_mse, "ratio"),
        row("rmse", err.rmse, "radiance"),
    ];
    if let Some(u) = &st.utilisation {
        for (phase, t) in [("camera", u.camera), ("lookups", u.lookups), ("gathers", u.gathers), ("render", u.render)] {
            rows.push(row(&format!("busy_fraction_{phase}"), t.busy_fraction, "ratio"));
        }
    }
    if b.path_spp > 0 {
        let sampler = Sampler::default().kind.name();
        let name = format!("writeup{}_path{}_b{}_{sampler}.exr", b.size, b.path_spp, b.cache.bounces);
        let path = cached_reference(b.reference_dir.as_deref(), &name, (b.size, b.size), || {
            let o = RenderOptions { spp: b.path_spp, threads: b.threads, ..Default::default() };
            let path = PathIntegrator { max_bounces: b.cache.bounces };
            Ok(path.render(&world, &o)?.film)
        })?;
        let e = compare(&ic.film.pixels, &path.pixels, None);
        rows.push(row("mare_vs_path", e.mean_abs_rel, "ratio"));
        rows.push(row("rel_mse_vs_path", e.rel_mse, "ratio"));
    }
    Ok(rows)
}

/// The cost of the snapshot-and-merge scheme for one order: its render time with snapshot
/// passes and its shared-cache arm's, at the same threads.
#[derive(Clone, Copy, Debug)]
pub struct Overhead {
    pub order: OrderKind,
    pub snapshot_seconds: f64,
    pub shared_seconds: f64,
}

/// One order's figures in [`orders_bench`].
#[derive(Clone, Debug)]
pub struct OrderResult {
    pub order: OrderKind,
    pub records: u64,
    pub gather_rays: u64,
    pub passes: u64,
    /// Fastest render at 1 thread and at `BenchSettings::threads`.
    pub seconds_1: f64,
    pub seconds_n: f64,
    /// Indirect buffer (ρ/π·E) against the same-sample reference's.
    pub indirect: ErrorMetrics,
    pub mean_one_sidedness: f64,
    /// Prepass: shading-pass misses and re-shaded pixels.
    pub shading_misses: u64,
    pub reshaded_pixels: u64,
}

/// The fill-order benchmark (§6.3 items 2–3): every user order at 1 and `b.threads` threads,
/// and the overhead of the snapshot/merge scheme: (psr, shared-psr) and (prepass, shared-prepass)
/// times at `b.threads`, where the shared arms insert into one locked cache at once (§4.5).
pub fn orders_bench(b: &BenchSettings) -> Result<(Vec<OrderResult>, Vec<Overhead>), BenchError> {
    let device = Device::new("")?;
    let world = b.world(&device)?;
    let (_, reference) = b.same_sample(&world)?;
    let mut results = Vec::new();
    for order in OrderKind::DETERMINISTIC {
        let (seconds_1, _) = timed(&world, &b.cache_render(order, 1), b.repeats)?;
        let (seconds_n, out) = timed(&world, &b.cache_render(order, b.threads), b.repeats)?;
        let st = cache_stats(&out)?;
        results.push(OrderResult {
            order,
            records: st.records as u64,
            gather_rays: st.gather_rays,
            passes: st.passes as u64,
            seconds_1,
            seconds_n,
            indirect: compare(indirect_of(&out)?, &reference, None),
            mean_one_sidedness: st.mean_one_sidedness,
            shading_misses: st.shading_misses,
            reshaded_pixels: st.reshaded_pixels,
        });
    }
    let mut overhead = Vec::new();
    for (order, shared) in [(OrderKind::Psr, OrderKind::SharedPsr), (OrderKind::Prepass, OrderKind::SharedPrepass)] {
        // Interleaved repeats, fastest of each, so both arms see the same machine state.
        let (mut t_snap, mut t_shared) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..b.repeats.max(1) {
            t_snap = t_snap.min(timed(&world, &b.cache_render(order, b.threads), 1)?.0);
            t_shared = t_shared.min(timed(&world, &b.cache_render(shared, b.threads), 1)?.0);
        }
        overhead.push(Overhead { order, snapshot_seconds: t_snap, shared_seconds: t_shared });
    }
    Ok((results, overhead))
}

/// [`orders_bench`] as rows `orders/<order>/<metric>` and `orders/<order>/snapshot_overhead`.
pub fn orders_rows(results: &[OrderResult], overhead: &[Overhead], threads: usize) -> Vec<Measurement> {
    let name = |o: OrderKind| o.name();
    let mut rows = Vec::new();
    for r in results {
        let row = |m: &str, v: f64, u: &'static str| Measurement::new(format!("orders/{}/{m}", name(r.order)), v, u);
        rows.extend([
            row("seconds_1_thread", r.seconds_1, "s"),
            row(&format!("seconds_{threads}_threads"), r.seconds_n, "s"),
            row("speed_up", r.seconds_1 / r.seconds_n, "x"),
            row("records", r.records as f64, "records"),
            row("passes", r.passes as f64, "passes"),
            row("indirect_mare", r.indirect.mean_abs_rel, "ratio"),
            row("indirect_rel_mse", r.indirect.rel_mse, "ratio"),
            row("mean_one_sidedness", r.mean_one_sidedness, "ratio"),
        ]);
        if r.order == OrderKind::Prepass {
            rows.push(row("shading_misses", r.shading_misses as f64, "samples"));
            rows.push(row("reshaded_pixels", r.reshaded_pixels as f64, "pixels"));
        }
    }
    for &Overhead { order, snapshot_seconds: snap, shared_seconds: shared } in overhead {
        let o = name(order);
        rows.push(Measurement::new(format!("orders/{o}/snapshot_seconds"), snap, "s"));
        rows.push(Measurement::new(format!("orders/{o}/shared_cache_seconds"), shared, "s"));
        rows.push(Measurement::new(format!("orders/{o}/snapshot_overhead"), 100.0 * (snap / shared - 1.0), "%"));
    }
    rows
}

/// [`orders_bench`]'s results as a markdown table (for the README).
pub fn orders_markdown(results: &[OrderResult], threads: usize) -> String {
    let mut s = format!(
        "| order | records | time 1 thread (s) | time {threads} threads (s) | speed-up | indirect MARE | indirect relMSE | mean one-sidedness |\n|---|---|---|---|---|---|---|---|\n"
    );
    for r in results {
        s += &format!(
            "| {} | {} | {:.3} | {:.3} | {:.2}× | {:.4} | {:.5} | {:.3} |\n",
            r.order.name(),
            r.records,
            r.seconds_1,
            r.seconds_n,
            r.seconds_1 / r.seconds_n,
            r.indirect.mean_abs_rel,
            r.indirect.rel_mse,
            r.mean_one_sidedness
        );
    }
    s
}

/// Adaptive rays of the ablation's "on" arm when the settings have none.
pub const ABLATION_ADAPTIVE_RAYS: u32 = 256;

/// One arm of [`ablation_bench`]: a change (`name`) on or off, the rest as `BenchSettings::cache`.
#[derive(Clone, Debug)]
pub struct AblationResult {
    pub name: &'static str,
    pub arm: String,
    pub records: u64,
    pub gather_rays: u64,
    /// Fastest render at `BenchSettings::threads` (arms interleaved, so they see the same machine).
    pub seconds: f64,
    /// Indirect buffer against the same-sample reference's.
    pub indirect: ErrorMetrics,
}

/// The arms of the ablation: (change, arm label, settings), each change with its off arm first.
pub fn ablation_arms(base: &CacheSettings, adaptive_rays: u32) -> Vec<(&'static str, String, CacheSettings)> {
    let with = |f: &dyn Fn(&mut CacheSettings)| {
        let mut s = base.clone();
        f(&mut s);
        s
    };
    let on = if base.adaptive_rays > 0 { base.adaptive_rays } else { adaptive_rays };
    vec![
        ("adaptive_gathers", "off".into(), with(&|s| s.adaptive_rays = 0)),
        ("adaptive_gathers", format!("on ({on} rays)"), with(&|s| s.adaptive_rays = on)),
        // The same extra rays spent as more strata instead (equal gather cost).
        ("adaptive_gathers", format!("off, {} strata rays", base.gather_rays + on), {
            with(&|s| {
                s.adaptive_rays = 0;
                s.gather_rays = base.gather_rays + on;
            })
        }),
        ("gradient_limit_floor", "off".into(), with(&|s| s.gradient_limit_floor = false)),
        ("gradient_limit_floor", "on".into(), with(&|s| s.gradient_limit_floor = true)),
        ("gradient_limit_floor", "limit off".into(), with(&|s| s.gradient_limit = false)),
        // Pixel selection (psr), and the overture against the full prepass (prepass order).
        ("pixel_selection", "off (every pixel)".into(), with(&|s| s.order = OrderKind::Psr)),
        ("pixel_selection", "on".into(), {
            with(&|s| {
                s.order = OrderKind::Psr;
                s.pixel_selection = true;
            })
        }),
        ("overture", "off (full prepass)".into(), with(&|s| s.order = OrderKind::Prepass)),
        ("overture", "on".into(), {
            with(&|s| {
                s.order = OrderKind::Prepass;
                s.prepass_order = PrepassOrder::Overture;
            })
        }),
    ]
}

/// The ablation benchmark: each change on and off in `order` (pixel selection and the overture
/// set their own order), same scene,
/// indirect error against the same-sample reference and time (fastest of `repeats`, interleaved).
pub fn ablation_bench(
    b: &BenchSettings,
    order: OrderKind,
    adaptive_rays: u32,
) -> Result<Vec<AblationResult>, BenchError> {
    arms_bench(b, ablation_arms(&CacheSettings { order, ..b.cache.clone() }, adaptive_rays))
}

/// Pixel selection on and off (psr) alone: the ablation's `pixel_selection` arms.
pub fn pixel_selection_bench(b: &BenchSettings) -> Result<Vec<AblationResult>, BenchError> {
    let arms = ablation_arms(&b.cache, ABLATION_ADAPTIVE_RAYS);
    arms_bench(b, arms.into_iter().filter(|(name, _, _)| *name == "pixel_selection").collect())
}

/// Renders each arm `b.repeats` times (interleaved) and grades it against the same-sample
/// reference.
fn arms_bench(
    b: &BenchSettings,
    arms: Vec<(&'static str, String, CacheSettings)>,
) -> Result<Vec<AblationResult>, BenchError> {
    let device = Device::new("")?;
    let world = b.world(&device)?;
    let (_, reference) = b.same_sample(&world)?;
    let opts = RenderOptions { spp: b.spp, threads: b.threads, aov: true, ..Default::default() };
    let mut best: Vec<Option<(f64, CacheRender)>> = vec![None; arms.len()];
    for _ in 0..b.repeats.max(1) {
        for (slot, (_, _, settings)) in best.iter_mut().zip(&arms) {
            let (t, out) = timed(&world, &(IrradianceCacheIntegrator::new(settings.clone()), opts.clone()), 1)?;
            if slot.as_ref().is_none_or(|(bt, _)| t < *bt) {
                *slot = Some((t, out));
            }
        }
    }
    let mut results = Vec::new();
    for ((name, arm, _), slot) in arms.into_iter().zip(best) {
        let (seconds, out) = slot.ok_or(BenchError::Missing("a render"))?;
        let st = cache_stats(&out)?;
        results.push(AblationResult {
            name,
            arm,
            records: st.records as u64,
            gather_rays: st.gather_rays,
            seconds,
            indirect: compare(indirect_of(&out)?, &reference, None),
        });
    }
    Ok(results)
}

/// [`ablation_bench`] as rows `ablation/<change>/<arm>/<metric>`.
pub fn ablation_rows(results: &[AblationResult]) -> Vec<Measurement> {
    let mut rows = Vec::new();
    for r in results {
        let arm = r.arm.replace([' ', ',', '(', ')'], "_");
        let row = |m: &str, v: f64, u: &'static str| Measurement::new(format!("ablation/{}/{arm}/{m}", r.name), v, u);
        rows.extend([
            row("seconds", r.seconds, "s"),
            row("records", r.records as f64, "records"),
            row("gather_rays", r.gather_rays as f64, "rays"),
            row("indirect_mare", r.indirect.mean_abs_rel, "ratio"),
            row("indirect_rel_mse", r.indirect.rel_mse, "ratio"),
        ]);
    }
    rows
}

/// [`ablation_bench`]'s results as a markdown table (for the README).
pub fn ablation_markdown(results: &[AblationResult], threads: usize) -> String {
    let mut s = format!(
        "| change | arm | records | gather rays | time {threads} threads (s) | indirect MARE | indirect relMSE |\n|---|---|---|---|---|---|---|\n"
    );
    for r in results {
        s += &format!(
            "| {} | {} | {} | {} | {:.3} | {:.4} | {:.5} |\n",
            r.name, r.arm, r.records, r.gather_rays, r.seconds, r.indirect.mean_abs_rel, r.indirect.rel_mse
        );
    }
    s
}

/// One arm of [`error_control_bench`].
#[derive(Clone, Debug)]
pub struct ErrorControlResult {
    pub error_control: ErrorControl,
    pub records: u64,
    /// Fastest render at `BenchSettings::threads`.
    pub seconds: f64,
    /// Indirect buffer (ρ/π·E) against the same-sample reference's.
    pub indirect: ErrorMetrics,
}

/// The error-control ablation (§3.7): Ward's split sphere against the Hessian radii, same
/// scene, order (`b.cache.order`), threshold and rays; records, time and indirect error.
pub fn error_control_bench(b: &BenchSettings) -> Result<Vec<ErrorControlResult>, BenchError> {
    let device = Device::new("")?;
    let world = b.world(&device)?;
    let (_, reference) = b.same_sample(&world)?;
    let mut results = Vec::new();
    for error_control in [ErrorControl::Ward, ErrorControl::Hessian] {
        let arm = BenchSettings { cache: CacheSettings { error_control, ..b.cache.clone() }, ..b.clone() };
        let (seconds, out) = timed(&world, &arm.cache_render(b.cache.order, b.threads), b.repeats)?;
        results.push(ErrorControlResult {
            error_control,
            records: cache_stats(&out)?.records as u64,
            seconds,
            indirect: compare(indirect_of(&out)?, &reference, None),
        });
    }
    Ok(results)
}

/// [`error_control_bench`] as rows `error_control/<ward|hessian>/<metric>`.
pub fn error_control_rows(results: &[ErrorControlResult]) -> Vec<Measurement> {
    let mut rows = Vec::new();
    for r in results {
        let row = |m: &str, v: f64, u: &'static str| {
            Measurement::new(format!("error_control/{}/{m}", r.error_control.name()), v, u)
        };
        rows.extend([
            row("records", r.records as f64, "records"),
            row("seconds", r.seconds, "s"),
            row("indirect_mare", r.indirect.mean_abs_rel, "ratio"),
            row("indirect_rel_mse", r.indirect.rel_mse, "ratio"),
        ]);
    }
    rows
}
