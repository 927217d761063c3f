//! `irrgrad bench --family`: the cache against the path tracer at equal error on a family of
//! scenes generated from a seed, not on one scene tuned for: scanned meshes instanced on a floor
//! (100 to 10,000 instances), tiny geometry (small boxes, as many), and terrain, each at its
//! own drawn scale, samples per pixel (1 to 16) and resolution (128² to 512²).
//!
//! Per scene: a path-traced reference with its own seed (so that it shares no samples with
//! the arms), the cache at the scene's spp, the path tracer at the scene's spp and at 4× it.
//! The path tracer's error is interpolated through its two arms in log-log (e ∝ s^k between
//! them, the −½ of pure noise beyond) and its time as linear in s; the cache's time over the
//! path tracer's time at the cache's error is the row that counts. Target: worst case ≤ 1.1
//! over the family.
use super::{fastest_in_turns, time_at_error, timed_render as timed, BenchError};
use crate::app::build_world;
use glam::{Mat4, Vec3};
use irrgrad::cache::{CacheSettings, FrameFallback};
use irrgrad::integrator::irradiance_cache::IrradianceCacheIntegrator;
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::Integrator;
use irrgrad::scene::{
    self, CameraDesc, Geometry, InstanceDesc, LightDesc, Material, ObjectDesc, SceneDescription, Shape, TriangleMesh,
};
use irrgrad_math::metrics::compare;
use irrgrad_math::sampler::{hash3, to_unit};
use std::fmt::Write;

/// What `--family` renders.
#[derive(Clone, Debug)]
pub struct FamilyBench {
    /// Seed of the family: the same seed, the same scenes.
    pub seed: u64,
    /// Scenes in the family (at least 12 for the target).
    pub scenes: usize,
    /// Smaller images and instance counts (128² at most, 1,000 instances at most).
    pub quick: bool,
    pub threads: usize,
}

/// The geometry a family scene is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// A scanned mesh (the shared dragon or bunny, else the terrain) instanced on a floor.
    ScannedInstances,
    /// Small boxes instanced on a floor: tiny geometry, many silhouettes.
    TinyBoxes,
    /// One procedural terrain mesh under a sun and a sky.
    Terrain,
}

/// One generated scene and the settings it is rendered at.
struct FamilyScene {
    name: String,
    desc: SceneDescription,
    size: u32,
    spp: u32,
}

/// A number in [0, 1) drawn for parameter `what` of scene `index`: a pure function of the seed.
fn draw(seed: u64, index: usize, what: u64) -> f64 {
    to_unit(hash3(seed, index as u64, what)) as f64
}

/// One of `choices`, drawn.
fn pick<T: Copy>(seed: u64, index: usize, what: u64, choices: &[T]) -> T {
    choices[((draw(seed, index, what) * choices.len() as f64) as usize).min(choices.len() - 1)]
}

/// Log-uniform in [lo, hi].
fn log_uniform(seed: u64, index: usize, what: u64, lo: f64, hi: f64) -> f64 {
    (lo.ln() + draw(seed, index, what) * (hi.ln() - lo.ln())).exp()
}

/// Scene `index` of the family of `seed`.
fn generate(b: &FamilyBench, index: usize, scanned: &Option<(String, Shape)>) -> Result<FamilyScene, BenchError> {
    let kind = [Kind::ScannedInstances, Kind::TinyBoxes, Kind::Terrain][index % 3];
    let sizes: &[u32] = if b.quick { &[64, 96, 128] } else { &[128, 192, 256, 384, 512] };
    let size = pick(b.seed, index, 1, sizes);
    let spp = pick(b.seed, index, 2, &[1u32, 2, 4, 8, 16]);
    let max_count = if b.quick { 1_000.0 } else { 10_000.0 };
    let count = log_uniform(b.seed, index, 3, 100.0, max_count).round() as usize;
    // Instance size as a fraction of the grid spacing: touching (1.3) to far apart (0.3).
    let scale = 0.3 + 1.0 * draw(b.seed, index, 4) as f32;
    let (name, desc) = match (kind, scanned) {
        (Kind::ScannedInstances, Some((mesh_name, shape))) => {
            (format!("{count} {mesh_name}s ×{scale:.2}"), instances_on_floor(shape.clone(), count, scale))
        }
        (Kind::TinyBoxes, _) | (Kind::ScannedInstances, None) => {
            (format!("{count} boxes ×{scale:.2}"), instances_on_floor(unit_box(), count, 0.5 * scale))
        }
        (Kind::Terrain, _) => {
            let triangles = log_uniform(b.seed, index, 5, 20_000.0, if b.quick { 100_000.0 } else { 2_000_000.0 });
            let triangles = triangles.round() as usize;
            (format!("terrain {}k triangles", triangles / 1000), terrain_scene(triangles))
        }
    };
    Ok(FamilyScene { name: format!("{name}, {size}², {spp} spp"), desc, size, spp })
}

/// The shared dragon, else the shared bunny, as one object-space shape; `None` when neither is
/// there (the scanned rows then use boxes).
fn scanned_mesh() -> Result<Option<(String, Shape)>, BenchError> {
    for (name, file) in [("dragon", "stanford-dragon/dragon_vrip.ply.gz"), ("bunny", "stanford-bunny/bunny.ply")] {
        let path = crate::dirs::shared_scene(file);
        if path.exists() {
            let mut desc = scene::load(&path)?;
            if let Some(shape) = desc.shapes.pop() {
                return Ok(Some((name.into(), shape)));
            }
        }
    }
    Ok(None)
}

/// A unit cube centred on the origin (object space).
fn unit_box() -> Shape {
    let mut positions = Vec::new();
    for i in 0..8u32 {
        positions.push(Vec3::new((i & 1) as f32 - 0.5, ((i >> 1) & 1) as f32 - 0.5, ((i >> 2) & 1) as f32 - 0.5));
    }
    // Two outward triangles per face.
    let faces: [[u32; 4]; 6] = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let indices = faces.iter().flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]]).collect();
    let mesh = TriangleMesh { positions, indices, ..Default::default() };
    Shape { geometry: Geometry::Triangles(mesh), material: 0, emission: None, alpha: None }
}

/// `count` instances of `shape` on a grid over a 1.4-wide floor, each turned by a fixed hash of
/// its index (no random numbers) and scaled to `scale` of the grid spacing, seen from above at
/// an angle under a sun and a sky; matte grey (material 0). The bench's dense scene is this
/// with the dragon at 1.3.
pub(super) fn instances_on_floor(shape: Shape, count: usize, scale: f32) -> SceneDescription {
    let Geometry::Triangles(mesh) = &shape.geometry else { unreachable!("family meshes are triangles") };
    let (lo, hi) =
        mesh.positions.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(l, h), p| (l.min(*p), h.max(*p)));
    let extent = (hi - lo).max_element().max(1e-6);
    let side = (count as f32).sqrt().ceil() as usize;
    let spacing = 1.1 / side as f32;
    let instances = (0..count)
        .map(|i| {
            let (gx, gz) = ((i % side) as f32, (i / side) as f32);
            let turn =
                ((i as u32).wrapping_mul(2_654_435_761) >> 8) as f32 / (1u32 << 24) as f32 * std::f32::consts::TAU;
            let at = Vec3::new((gx + 0.5) * spacing - 0.55, 0.0, (gz + 0.5) * spacing - 0.55);
            let world_from_object = Mat4::from_translation(at)
                * Mat4::from_rotation_y(turn)
                * Mat4::from_scale(Vec3::splat(scale * spacing / extent))
                * Mat4::from_translation(-Vec3::new((lo.x + hi.x) * 0.5, lo.y, (lo.z + hi.z) * 0.5));
            InstanceDesc { object: 0, world_from_object }
        })
        .collect();
    let floor = floor_square(0.7);
    SceneDescription {
        camera: look_at(Vec3::new(0.0, 0.75, 0.95), Vec3::new(0.0, 0.0, 0.05), 50.0),
        materials: vec![Material::matte(Vec3::splat(0.6))],
        shapes: vec![Shape { geometry: Geometry::Triangles(floor), material: 0, emission: None, alpha: None }],
        objects: vec![ObjectDesc { name: "instance".into(), shapes: vec![shape] }],
        instances,
        lights: sun_and_sky(),
        ..Default::default()
    }
}

/// A square floor at y = 0 from −`half` to `half` in x and z, facing up.
pub(super) fn floor_square(half: f32) -> TriangleMesh {
    TriangleMesh {
        positions: vec![
            Vec3::new(-half, 0.0, -half),
            Vec3::new(half, 0.0, -half),
            Vec3::new(half, 0.0, half),
            Vec3::new(-half, 0.0, half),
        ],
        indices: vec![[0, 2, 1], [0, 3, 2]],
        ..Default::default()
    }
}

/// The procedural terrain of `irrgrad generate` with `triangles` triangles, seen at a low angle.
fn terrain_scene(triangles: usize) -> SceneDescription {
    let mesh = crate::procedural::terrain(triangles);
    SceneDescription {
        camera: look_at(Vec3::new(0.0, 0.9, 2.4), Vec3::ZERO, 45.0),
        materials: vec![Material::matte(Vec3::new(0.45, 0.4, 0.3))],
        shapes: vec![Shape { geometry: Geometry::Triangles(mesh), material: 0, emission: None, alpha: None }],
        lights: sun_and_sky(),
        ..Default::default()
    }
}

fn look_at(eye: Vec3, target: Vec3, fov_degrees: f32) -> CameraDesc {
    CameraDesc {
        world_from_camera: irrgrad_math::transform::look_at(eye, target, Vec3::Y).inverse(),
        fov_degrees,
        ..Default::default()
    }
}

fn sun_and_sky() -> Vec<LightDesc> {
    vec![
        LightDesc::Distant { direction: Vec3::new(-0.4, -1.0, -0.3).normalize(), irradiance: Vec3::splat(2.5) },
        LightDesc::Infinite { radiance: Vec3::splat(0.3) },
    ]
}

/// One scene's measurement.
struct FamilyRow {
    name: String,
    cache: Arm,
    path: [Arm; 2],
    /// Cache time ÷ the path tracer's time at the cache's error (fitted).
    ratio: f64,
    /// The same with the frame forecast's choice forced: records (`--frame-fallback off`), and
    /// bounce rays (`on`).
    records_ratio: f64,
    bounce_ratio: f64,
    /// Records per pixel of the records arm, and the forecast of the default arm (`--stats` keys).
    records_per_pixel: f64,
    forecast: Option<serde_json::Value>,
}

/// One timed render and its error.
#[derive(Clone, Copy)]
struct Arm {
    spp: u32,
    seconds: f64,
    mare: f64,
}

/// The path tracer's time at error `e`, from its two arms ([`time_at_error`]:
/// log-log interpolation of error against spp, time linear in spp, error ∝ spp^(−½) beyond).
fn path_time_at_error(arms: &[Arm; 2], e: f64) -> f64 {
    let curve = arms.map(|a| (a.spp as f64, a.seconds, a.mare));
    time_at_error(&curve, e).unwrap_or(f64::NAN)
}

/// An arm's turn repeats its render until this much time has passed, and counts the mean.
const BATCH_SECONDS: f64 = 0.3;

/// Seed of every reference image: not the arms' (0), so that no arm shares its samples.
const REFERENCE_SEED: u32 = 0x00c0_ffee;

fn measure(scene: &FamilyScene, threads: usize, quick: bool) -> Result<FamilyRow, BenchError> {
    let (_device, world) = build_world(&scene.desc, &scene.name, scene.size, scene.size)?;
    let with =
        |frame_fallback| IrradianceCacheIntegrator::new(CacheSettings { frame_fallback, ..CacheSettings::default() });
    let (auto, records, bounce) = (with(FrameFallback::Auto), with(FrameFallback::Off), with(FrameFallback::On));
    let path = PathIntegrator { max_bounces: 1 };
    let reference_spp = if quick { 64 } else { 256 }.max(16 * scene.spp);
    let (_, reference) = timed(&world, &path, reference_spp, REFERENCE_SEED, threads)?;
    let s = scene.spp;
    let arms: [(&dyn Integrator, u32); 5] = [(&auto, s), (&records, s), (&bounce, s), (&path, s), (&path, 4 * s)];
    // Five turns, each the mean of renders repeated for at least `BATCH_SECONDS`: the quick
    // scenes render in tens of milliseconds, where a descheduled thread weighs most.
    let renders = fastest_in_turns(&arms, 5, 2.0, |&(integrator, spp)| {
        let (mut total, mut count) = (0.0, 0);
        loop {
            let (seconds, out) = timed(&world, integrator, spp, 0, threads)?;
            (total, count) = (total + seconds, count + 1);
            if total >= BATCH_SECONDS {
                return Ok((total / count as f64, out));
            }
        }
    })?;
    let details = |k: usize| renders.get(k).map(|r| r.1.details.clone()).unwrap_or_default();
    let (auto_details, records_details) = (details(0), details(1));
    let measured: Vec<Arm> = arms
        .iter()
        .zip(&renders)
        .map(|(&(_, spp), (seconds, out))| Arm {
            spp,
            seconds: *seconds,
            mare: compare(&out.film.pixels, &reference.film.pixels, None).mean_abs_rel,
        })
        .collect();
    let [cache, records, bounce, p1, p2] = measured[..] else { return Err(BenchError::Missing("an arm")) };
    let path = [p1, p2];
    let ratio = |a: Arm| a.seconds / path_time_at_error(&path, a.mare);
    Ok(FamilyRow {
        name: scene.name.clone(),
        cache,
        path,
        ratio: ratio(cache),
        records_ratio: ratio(records),
        bounce_ratio: ratio(bounce),
        records_per_pixel: records_details.get("records_per_pixel").and_then(|v| v.as_f64()).unwrap_or(0.0),
        forecast: auto_details.get("forecast").cloned(),
    })
}

/// Runs the family and returns its Markdown table, worst case last.
pub fn family_table(b: &FamilyBench) -> Result<String, BenchError> {
    let scanned = scanned_mesh()?;
    let mut rows = Vec::new();
    for index in 0..b.scenes {
        let scene = generate(b, index, &scanned)?;
        eprintln!("family {}/{}: {}", index + 1, b.scenes, scene.name);
        rows.push(measure(&scene, b.threads, b.quick)?);
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Family of seed {} ({} scenes; references: path tracer, own seed): cache time ÷ path time at the cache's error\n",
        b.seed, b.scenes
    );
    let _ = writeln!(s, "| scene | cache s | cache MARE | path s (spp) | path MARE | path s (4× spp) | path MARE | cache ÷ path at equal error | records only | bounce rays only | forecast |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let field = |key: &str| r.forecast.as_ref().and_then(|f| f.get(key));
        let bounce = field("bounce_sampling").and_then(|v| v.as_bool());
        let rays = field("bounce_rays_per_sample").and_then(|v| v.as_u64()).unwrap_or(0);
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.4} | {:.3} | {:.4} | {:.3} | {:.4} | {:.2} | {:.2} | {:.2} | {} |",
            r.name,
            r.cache.seconds,
            r.cache.mare,
            r.path[0].seconds,
            r.path[0].mare,
            r.path[1].seconds,
            r.path[1].mare,
            r.ratio,
            r.records_ratio,
            r.bounce_ratio,
            match bounce {
                Some(true) => format!("bounce rays, {rays} a sample"),
                Some(false) => "records".into(),
                None => "none".into(),
            }
        );
    }
    let _ = writeln!(
        s,
        "\nWhat the forecast saw (`--stats` key `forecast`; records per pixel: forecast, and the records arm's):\n"
    );
    let _ = writeln!(s, "| scene | direct deviation | bounce deviation | records/px forecast | records/px | cache rays forecast | bounce rays forecast | validity px | turning |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let f = |k: &str| r.forecast.as_ref().and_then(|f| f.get(k)).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.3} | {:.4} | {:.4} | {:.3e} | {:.3e} | {:.1} | {:.3} |",
            r.name,
            f("direct_deviation"),
            f("bounce_deviation"),
            f("records_per_pixel"),
            r.records_per_pixel,
            f("cache_rays"),
            f("bounce_rays"),
            f("validity_pixels"),
            f("turning_share"),
        );
    }
    let json: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "scene": r.name, "spp": r.cache.spp, "ratio": r.ratio, "records_ratio": r.records_ratio,
                "bounce_ratio": r.bounce_ratio, "records_per_pixel": r.records_per_pixel, "forecast": r.forecast,
            })
        })
        .collect();
    let path = crate::dirs::work(&format!("bench-family-seed-{}.json", b.seed));
    if std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap_or_default()).is_ok() {
        let _ = writeln!(s, "\nThe rows as JSON: {}", path.display());
    }
    if let Some(worst) = rows.iter().max_by(|a, b| a.ratio.total_cmp(&b.ratio)) {
        let _ = writeln!(s, "\nworst case: {:.2} ({}); target ≤ 1.1", worst.ratio, worst.name);
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_returns_the_arms_own_times_at_their_errors() {
        let arms = [Arm { spp: 4, seconds: 1.0, mare: 0.08 }, Arm { spp: 16, seconds: 3.4, mare: 0.04 }];
        assert!((path_time_at_error(&arms, 0.08) - 1.0).abs() < 1e-9);
        assert!((path_time_at_error(&arms, 0.04) - 3.4).abs() < 1e-9);
        // Halfway in log error: 8 spp, 1.0 + 0.2·4 = 1.8 s.
        assert!((path_time_at_error(&arms, 0.08 / 2f64.sqrt()) - 1.8).abs() < 1e-9);
    }

    #[test]
    fn the_family_is_a_function_of_its_seed() {
        let b = FamilyBench { seed: 7, scenes: 12, quick: true, threads: 1 };
        let names = |b: &FamilyBench| -> Vec<String> {
            (0..b.scenes).map(|i| generate(b, i, &None).map(|s| s.name).unwrap_or_default()).collect()
        };
        assert_eq!(names(&b), names(&b));
        assert_ne!(names(&b), names(&FamilyBench { seed: 8, ..b.clone() }));
    }
}
