//! The irradiance-cache benchmarks on the write-up scene (`scenes/writeup.pbrt`): the issue-3
//! figures of one cache render ([`irradiance_cache_bench`]) and the fill-order comparison
//! ([`orders_bench`]: time at 1 and 2 threads, records, indirect-buffer error, one-sidedness, and
//! the cost of the snapshot/merge scheme against an unsynchronised shared cache). Errors use
//! [`crate::metrics::compare`] (per channel; the scene is grey, so it equals luminance there).
use crate::cache::order::OrderKind;
use crate::embree::Device;
use crate::film::{Aov, Film};
use crate::metrics::{compare, ErrorMetrics};
use crate::render::{self, IntegratorKind, RenderOptions, RenderOutput};
use crate::scene::{SceneDescription, SceneError, TriangleMesh};
use crate::world::World;
use glam::Vec3;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A quad p0, p0+e1, p0+e1+e2, p0+e2 as two triangles (test scenes build receivers with it).
pub fn quad(p0: Vec3, e1: Vec3, e2: Vec3) -> TriangleMesh {
    TriangleMesh {
        positions: vec![p0, p0 + e1, p0 + e1 + e2, p0 + e2],
        indices: vec![[0, 1, 2], [0, 2, 3]],
        normals: None,
        flip_orientation: false,
    }
}

/// `scenes/writeup.pbrt`: the write-up's box, grey sphere, blocker and spot light.
pub fn writeup_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/writeup.pbrt")
}

/// The write-up scene, loaded from [`writeup_path`] (the film size comes from `World::build`).
pub fn writeup_scene() -> Result<SceneDescription, SceneError> {
    crate::scene::load(&writeup_path())
}

/// The indirect-light buffer (ρ/π·E at the first hit) of a render made with `aov` on.
pub fn indirect_of(out: &RenderOutput) -> Option<Vec<Vec3>> {
    out.film.rgb_layer("indirect").map(<[Vec3]>::to_vec)
}

/// A path-traced reference at the same camera samples as a `spp` render: per camera sample,
/// emitted + direct light (the same next-event sample as every integrator draws) plus the
/// first bounce estimated with `paths` cosine-distributed bounce rays on a jittered √paths × √paths
/// grid, each traced by the path tracer's transport (`incident_radiance`, `bounces − 1` more
/// bounces, environment on a miss). Converges to `IntegratorKind::Path` with
/// `max_bounces = bounces` while sharing the cache's camera samples (no pixel-filter mismatch).
/// The film has the `direct` and `indirect` layers (as `--aov`).
pub fn same_sample_reference(
    world: &World,
    spp: u32,
    paths: u32,
    bounces: u32,
    threads: usize,
) -> Result<RenderOutput, String> {
    use crate::integrator::{direct_lighting, incident_radiance};
    use crate::sampler::{cosine_hemisphere, hash3, Frame, Stream};
    let opts =
        RenderOptions { integrator: IntegratorKind::Path, spp, max_bounces: bounces, threads, ..Default::default() };
    let side = (paths as f32).sqrt().ceil().max(1.0) as u32;
    let (mut out, [_, direct, indirect]) = render::render_pixel_layers(world, &opts, |tracer, raster, stream| {
        let Some(hit) = tracer.intersect(&world.camera.ray(raster), crate::embree::Coherence::Coherent) else {
            return [world.environment, world.environment, Vec3::ZERO];
        };
        let direct = hit.emitted + direct_lighting(tracer, &hit, stream);
        if hit.reflectance == Vec3::ZERO {
            return [direct, direct, Vec3::ZERO];
        }
        let frame = Frame::new(hit.normal);
        let key = hash3(0x5eed_0f7e_5f00, raster.x.to_bits() as u64, raster.y.to_bits() as u64);
        let mut sum = Vec3::ZERO;
        for k in 0..side * side {
            let mut s = Stream::new(key, k as u64);
            let j = s.next2();
            let u = glam::Vec2::new(((k % side) as f32 + j.x) / side as f32, ((k / side) as f32 + j.y) / side as f32);
            let w = frame.to_world(cosine_hemisphere(u));
            if w.dot(hit.geometric_normal) <= 0.0 {
                continue;
            }
            let ray = crate::embree::Ray::new(hit.spawn(w), w);
            sum += incident_radiance(tracer, &ray, bounces.saturating_sub(1), true, &mut s).0;
        }
        // Cosine sampling: ρ/π · L cos θ / (cos θ / π) = ρ L per path.
        let indirect = hit.reflectance * sum / (side * side) as f32;
        [direct + indirect, direct, indirect]
    })
    .map_err(|e| e.to_string())?;
    out.film.layers.push(("direct".into(), Aov::Rgb(direct)));
    out.film.layers.push(("indirect".into(), Aov::Rgb(indirect)));
    Ok(out)
}

/// One benchmark row: (name, value, unit).
pub type BenchRow = (String, f64, &'static str);

/// What the irradiance-cache benchmarks render.
#[derive(Clone, Debug)]
pub struct BenchSettings {
    /// Image side in pixels (square). Default 512.
    pub size: u32,
    /// Cache settings (default: `CacheSettings::default()`: 512 gather rays, a = 0.1, 1 bounce).
    pub cache: crate::cache::CacheSettings,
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

    fn world(&self, device: &Device) -> Result<World, String> {
        let desc = writeup_scene().map_err(|e| e.to_string())?;
        World::build(device, &desc, self.size, self.size).map_err(|e| e.to_string())
    }

    fn options(&self, order: OrderKind, threads: usize) -> RenderOptions {
        let mut opts = RenderOptions {
            integrator: IntegratorKind::IrradianceCache,
            spp: self.spp,
            max_bounces: self.cache.bounces,
            threads,
            ..Default::default()
        };
        opts.cache = self.cache.clone();
        opts.cache.order = order;
        opts.cache.aov = true;
        opts
    }

    /// The same-sample reference (image, indirect buffer), from `reference_dir` when there.
    pub fn same_sample(&self, world: &World) -> Result<(Vec<Vec3>, Vec<Vec3>), String> {
        let stem = format!("writeup{}_same{}x{}_b{}", self.size, self.spp, self.reference_paths, self.cache.bounces);
        let mut rendered = None;
        let mut get = |which: &str| {
            cached_reference(self.reference_dir.as_deref(), &format!("{stem}_{which}.exr"), self.size, || {
                if rendered.is_none() {
                    rendered = Some(
                        same_sample_reference(world, self.spp, self.reference_paths, self.cache.bounces, self.threads)?
                            .film,
                    );
                }
                let film = rendered.as_ref().ok_or("no reference")?;
                let pixels = if which == "image" {
                    film.pixels.clone()
                } else {
                    film.rgb_layer(which).ok_or("no layer")?.to_vec()
                };
                Ok(Film::from_pixels(self.size, self.size, pixels))
            })
        };
        Ok((get("image")?.pixels, get("indirect")?.pixels))
    }
}

/// Renders with `render` unless `dir/name` holds an EXR of the right size.
fn cached_reference(
    dir: Option<&Path>,
    name: &str,
    size: u32,
    render: impl FnOnce() -> Result<Film, String>,
) -> Result<Film, String> {
    let path = dir.map(|d| d.join(name));
    if let Some(f) =
        path.as_deref().and_then(|p| crate::film::read_exr_rgb(p).ok()).filter(|f| f.width == size && f.height == size)
    {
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
fn timed(world: &World, opts: &RenderOptions, repeats: u32) -> Result<(f64, RenderOutput), String> {
    let mut best: Option<(f64, RenderOutput)> = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        let out = render::render(world, opts).map_err(|e| e.to_string())?;
        let t = t0.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|(bt, _)| t < *bt) {
            best = Some((t, out));
        }
    }
    best.ok_or_else(|| "no render".into())
}

fn stat(out: &RenderOutput, key: &str) -> f64 {
    out.extra.get(key).and_then(|v| v.as_f64()).unwrap_or(0.0)
}

/// The issue-3 benchmark: times one cache render (fastest of `repeats`, order of `b.cache`) and
/// compares it with path-traced references. Rows: `ic/total_seconds` (render call, wall; target
/// ≤ 1 s at 512²), the cache's stats (records, gather rays and throughput — target ≥ 3 Mrays/s —,
/// lookups), and `mare` = mean |x − r|/(r + 0.01) (target ≤ 0.05), `rel_mse`, `rmse` of the
/// image against the same-sample reference (isolates the cache: same camera samples, same direct
/// light) and, with `path_spp` > 0, against `IntegratorKind::Path` (`*_vs_path`: also counts
/// the pixel-filter difference of 1 spp against many).
pub fn irradiance_cache_bench(b: &BenchSettings) -> Result<Vec<BenchRow>, String> {
    let device = Device::new("").map_err(|e| e.to_string())?;
    let world = b.world(&device)?;
    let (total, ic) = timed(&world, &b.options(b.cache.order, b.threads), b.repeats)?;
    let (same, _) = b.same_sample(&world)?;
    let err = compare(&ic.film.pixels, &same, None);
    let g = |k: &str| stat(&ic, k);
    let row = |n: &str, v: f64, u: &'static str| (format!("ic/{n}"), v, u);
    let mut rows = vec![
        row("total_seconds", total, "s"),
        row("records", g("records"), "records"),
        row("gather_rays", g("gather_rays"), "rays"),
        row("gather_seconds", g("gather_seconds"), "s"),
        row("gather_throughput", g("gather_mrays_per_second"), "Mrays/s"),
        row("all_rays_throughput", ic.rays as f64 / ic.seconds / 1e6, "Mrays/s"),
        row("lookups", g("lookups"), "lookups"),
        row("lookup_hit_rate", g("lookup_hit_rate"), "ratio"),
        row("lookup_seconds", g("lookup_seconds"), "s"),
        row("camera_seconds", g("camera_seconds"), "s"),
        row("mare", err.mean_abs_rel, "ratio"),
        row("rel_mse", err.rel_mse, "ratio"),
        row("rmse", err.rmse, "radiance"),
    ];
    if b.path_spp > 0 {
        let name = format!("writeup{}_path{}_b{}.exr", b.size, b.path_spp, b.cache.bounces);
        let path = cached_reference(b.reference_dir.as_deref(), &name, b.size, || {
            let o = RenderOptions {
                integrator: IntegratorKind::Path,
                spp: b.path_spp,
                max_bounces: b.cache.bounces,
                threads: b.threads,
                ..Default::default()
            };
            render::render(&world, &o).map(|o| o.film).map_err(|e| e.to_string())
        })?;
        let e = compare(&ic.film.pixels, &path.pixels, None);
        rows.push(row("mare_vs_path", e.mean_abs_rel, "ratio"));
        rows.push(row("rel_mse_vs_path", e.rel_mse, "ratio"));
    }
    Ok(rows)
}

/// (order, seconds with snapshot passes, seconds of its shared-cache arm) at the same threads.
pub type Overhead = (OrderKind, f64, f64);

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
pub fn orders_bench(b: &BenchSettings) -> Result<(Vec<OrderResult>, Vec<Overhead>), String> {
    let device = Device::new("").map_err(|e| e.to_string())?;
    let world = b.world(&device)?;
    let (_, reference) = b.same_sample(&world)?;
    let mut results = Vec::new();
    for order in crate::compare::lists::all_values::<OrderKind>() {
        let (seconds_1, _) = timed(&world, &b.options(order, 1), b.repeats)?;
        let (seconds_n, out) = timed(&world, &b.options(order, b.threads), b.repeats)?;
        let indirect = indirect_of(&out).ok_or("no indirect layer")?;
        let g = |k: &str| stat(&out, k) as u64;
        results.push(OrderResult {
            order,
            records: g("records"),
            gather_rays: g("gather_rays"),
            passes: g("passes"),
            seconds_1,
            seconds_n,
            indirect: compare(&indirect, &reference, None),
            mean_one_sidedness: stat(&out, "mean_one_sidedness"),
            shading_misses: g("shading_misses"),
            reshaded_pixels: g("reshaded_pixels"),
        });
    }
    let mut overhead = Vec::new();
    for (order, shared) in [(OrderKind::Psr, OrderKind::SharedPsr), (OrderKind::Prepass, OrderKind::SharedPrepass)] {
        // Interleaved repeats, fastest of each, so both arms see the same machine state.
        let (mut t_snap, mut t_shared) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..b.repeats.max(1) {
            t_snap = t_snap.min(timed(&world, &b.options(order, b.threads), 1)?.0);
            t_shared = t_shared.min(timed(&world, &b.options(shared, b.threads), 1)?.0);
        }
        overhead.push((order, t_snap, t_shared));
    }
    Ok((results, overhead))
}

/// [`orders_bench`] as rows `orders/<order>/<metric>` and `orders/<order>/snapshot_overhead`.
pub fn orders_rows(results: &[OrderResult], overhead: &[Overhead], threads: usize) -> Vec<BenchRow> {
    let name = |o: OrderKind| crate::compare::lists::value_name(&o);
    let mut rows = Vec::new();
    for r in results {
        let row = |m: &str, v: f64, u: &'static str| (format!("orders/{}/{m}", name(r.order)), v, u);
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
    for &(o, snap, shared) in overhead {
        rows.push((format!("orders/{}/snapshot_seconds", name(o)), snap, "s"));
        rows.push((format!("orders/{}/shared_cache_seconds", name(o)), shared, "s"));
        rows.push((format!("orders/{}/snapshot_overhead", name(o)), 100.0 * (snap / shared - 1.0), "%"));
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
            crate::compare::lists::value_name(&r.order),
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
