//! `irrgrad bench --many-lights`: the light samplers on a family of many-light scenes generated
//! from a seed, not on one scene tuned for: small two-sided quad lights (100 to 100,000,
//! log-uniform) over spheres and a floor, and emissive triangle meshes (tessellated spheres and
//! wavy ceiling patches, 1,000 to 100,000 triangles in all); the first row is always the same
//! scene of 2,000 quads.
//!
//! Per scene, direct light at 16 spp with each sampler (`exhaustive`, `bvh`, `auto`, `power`),
//! the arms timed in turns (`fastest_in_turns`), against a reference of its own seed (512
//! spp; kept under `target/bench-references/`), the pixels that see an emitter or the empty
//! background (and their neighbours) left out (`graded_pixels`). `auto`'s image is the one of
//! the sampler it runs, bit for bit, so the two share the faster of their times
//! (`pool_auto_with_its_arm`). Efficiency is 1 / (relMSE × time); the rows that count are
//! `auto`'s over the better of `exhaustive` and `bvh`, and `bvh`'s over `exhaustive`'s
//! (`docs/light-sampling.md`, "Light BVH").
use super::cache::cached_reference as cached;
use super::{fastest_in_turns, BenchError};
use crate::app::build_world;
use glam::{Vec2, Vec3};
use irrgrad::embree::Coherence;
use irrgrad::film::Film;
use irrgrad::integrator::{self, IntegratorKind, RenderOptions};
use irrgrad::light::LightSamplerKind;
use irrgrad::scene::{AreaEmission, CameraDesc, Geometry, Material, SceneDescription, Shape, TriangleMesh};
use irrgrad::world::World;
use irrgrad_math::metrics::compare;
use irrgrad_math::sampler::{hash3, to_unit, Sampler};
use irrgrad_math::settings::Choice;
use std::f32::consts::{PI, TAU};
use std::fmt::Write;

/// What `--many-lights` renders.
#[derive(Clone, Debug)]
pub struct ManyLightsBench {
    /// Seed of the family: the same seed, the same scenes (the fixed 2,000-quad row aside).
    pub seed: u64,
    /// Scenes drawn from the seed (after the fixed row).
    pub scenes: usize,
    /// Smaller images, references and light counts.
    pub quick: bool,
    pub threads: usize,
}

impl ManyLightsBench {
    fn size(&self) -> (u32, u32) {
        if self.quick {
            (128, 96)
        } else {
            (256, 192)
        }
    }
    fn reference_spp(&self) -> u32 {
        if self.quick {
            256
        } else {
            512
        }
    }
    /// Timed renders of each arm, in turns.
    fn repeats(&self) -> u32 {
        if self.quick {
            4
        } else {
            3
        }
    }
    fn max_quads(&self) -> f64 {
        if self.quick {
            20_000.0
        } else {
            100_000.0
        }
    }
}

/// Camera samples per pixel of every arm.
const SPP: u32 = 16;

/// Seed of every reference image: not the arms' (0), so that no arm shares its samples.
const REFERENCE_SEED: u32 = 0x5eed_0512;

/// The samplers compared, in the order they take turns.
const ARMS: [LightSamplerKind; 4] =
    [LightSamplerKind::Exhaustive, LightSamplerKind::Bvh, LightSamplerKind::Auto, LightSamplerKind::Power];

/// One generated scene.
pub struct ManyLightScene {
    pub name: String,
    pub desc: SceneDescription,
}

/// A number in [0, 1) drawn for parameter `what` of item `index` of scene `scene`.
fn draw(seed: u64, scene: u64, index: u64, what: u64) -> f32 {
    to_unit(hash3(seed ^ scene.wrapping_mul(0x9e37_79b9_7f4a_7c15), index, what))
}

/// The floor, the spheres on it (at most 1.6 high) and the camera every scene shares (drawn
/// from `seed`).
fn stage(seed: u64) -> SceneDescription {
    let floor = super::family::floor_square(8.0);
    let mut materials = vec![Material::matte(Vec3::splat(0.6))];
    let mut shapes = vec![Shape { geometry: Geometry::Triangles(floor), material: 0, emission: None, alpha: None }];
    // 16 spheres on a jittered 4 × 4 grid, of their own colours.
    for i in 0..16u64 {
        let d = |what| draw(seed, 0, i, what);
        let radius = 0.3 + 0.5 * d(0);
        let x = -4.5 + 3.0 * (i % 4) as f32 + 1.2 * (d(1) - 0.5);
        let z = -4.5 + 3.0 * (i / 4) as f32 + 1.2 * (d(2) - 0.5);
        materials.push(Material::matte(Vec3::new(0.3 + 0.5 * d(3), 0.3 + 0.5 * d(4), 0.3 + 0.5 * d(5))));
        shapes.push(Shape {
            geometry: Geometry::Sphere { center: Vec3::new(x, radius, z), radius, flip_orientation: false },
            material: materials.len() - 1,
            emission: None,
            alpha: None,
        });
    }
    // Below the lights, looking down: no emitter is in view (the mask then leaves out little).
    let eye = Vec3::new(0.0, 1.6, 5.5);
    let camera = CameraDesc {
        world_from_camera: irrgrad_math::transform::look_at(eye, Vec3::new(0.0, 0.0, -0.5), Vec3::Y).inverse(),
        fov_degrees: 40.0,
        ..Default::default()
    };
    SceneDescription { camera, materials, shapes, ..Default::default() }
}

fn emission(radiance: Vec3, two_sided: bool) -> Option<AreaEmission> {
    Some(AreaEmission { radiance, two_sided, samples: 1 })
}

/// A warm-to-cool tint drawn for a light.
fn tint(t: f32) -> Vec3 {
    Vec3::new(1.2 - 0.5 * t, 1.0, 0.7 + 0.6 * t)
}

/// `count` small two-sided quads of random orientation between 1.7 and 3.2 over the stage (above
/// the spheres and the camera); their total power does not depend on `count`.
pub fn quad_scene(seed: u64, scene: u64, count: usize) -> ManyLightScene {
    let mut desc = stage(seed);
    let side = 0.12f32;
    let radiance = 40.0 * 2000.0 / count as f32;
    for i in 0..count as u64 {
        let d = |what| draw(seed, scene + 1, i, what);
        let centre = Vec3::new(12.0 * (d(0) - 0.5), 1.7 + 1.5 * d(1), 12.0 * (d(2) - 0.5));
        let n = irrgrad_math::sampler::uniform_sphere(Vec2::new(d(3), d(4)));
        let frame = irrgrad_math::sampler::Frame::new(n);
        let turn = TAU * d(5);
        let (ex, ey) = (
            frame.to_world(Vec3::new(turn.cos(), turn.sin(), 0.0)),
            frame.to_world(Vec3::new(-turn.sin(), turn.cos(), 0.0)),
        );
        let (ex, ey) = (ex * 0.5 * side, ey * 0.5 * side);
        let mesh = TriangleMesh {
            positions: vec![centre - ex - ey, centre + ex - ey, centre + ex + ey, centre - ex + ey],
            indices: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        };
        desc.shapes.push(Shape {
            geometry: Geometry::Triangles(mesh),
            material: 0,
            emission: emission(radiance * tint(d(6)), true),
            alpha: None,
        });
    }
    ManyLightScene { name: format!("{count} quads"), desc }
}

/// A UV sphere of about `triangles` triangles, wound outwards (its emitting side).
fn uv_sphere(centre: Vec3, radius: f32, triangles: usize) -> TriangleMesh {
    let rings = ((triangles as f32 / 4.0).sqrt().round() as u32).max(3);
    let segments = 2 * rings;
    let mut positions = Vec::new();
    for r in 0..=rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = TAU * s as f32 / segments as f32;
            let d = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            positions.push(centre + radius * d);
        }
    }
    let at = |r: u32, s: u32| r * segments + s % segments;
    let mut indices = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let (a, b, c, d) = (at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s));
            if r > 0 {
                indices.push([a, b, c]);
            }
            if r + 1 < rings {
                indices.push([a, c, d]);
            }
        }
    }
    TriangleMesh { positions, indices, ..Default::default() }
}

/// A wavy square patch facing down at height `y`, of about `triangles` triangles.
fn ceiling_patch(centre: Vec3, half: f32, triangles: usize, phase: f32) -> TriangleMesh {
    let n = ((triangles as f32 / 2.0).sqrt().round() as u32).max(2);
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f32 / n as f32 * 2.0 - 1.0, j as f32 / n as f32 * 2.0 - 1.0);
            let bump = 0.15 * half * ((3.0 * u + phase).sin() * (2.0 * v - phase).cos());
            positions.push(centre + Vec3::new(u * half, bump, v * half));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            // Wound so that (b − a) × (c − a) points down.
            indices.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            indices.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    TriangleMesh { positions, indices, ..Default::default() }
}

/// `count` emissive meshes (tessellated spheres floating over the stage and wavy patches facing
/// down, alternately) of `triangles` triangles in all.
pub fn mesh_scene(seed: u64, scene: u64, count: usize, triangles: usize) -> ManyLightScene {
    let mut desc = stage(seed);
    let each = (triangles / count).max(8);
    let mut made = 0;
    for i in 0..count as u64 {
        let d = |what| draw(seed, scene + 1, i, what);
        let centre = Vec3::new(10.0 * (d(0) - 0.5), 2.1 + 0.8 * d(1), 10.0 * (d(2) - 0.5));
        let (mesh, radiance) = if i % 2 == 0 {
            let radius = 0.1 + 0.25 * d(3);
            (uv_sphere(centre, radius, each), 3.0 / (radius * radius))
        } else {
            let half = 0.2 + 0.4 * d(3);
            (ceiling_patch(Vec3::new(centre.x, 3.2, centre.z), half, each, TAU * d(4)), 3.0 / (half * half))
        };
        made += mesh.indices.len();
        desc.shapes.push(Shape {
            geometry: Geometry::Triangles(mesh),
            material: 0,
            emission: emission(radiance * 0.2 * tint(d(5)), false),
            alpha: None,
        });
    }
    ManyLightScene { name: format!("{count} emissive meshes, {made} triangles"), desc }
}

/// The fixed 2,000-quad row, then `scenes` drawn from the seed: quads (N log-uniform from 100
/// to the bench's largest) and, every third, emissive meshes (9 to 40 of them, 1,000 to
/// 100,000 triangles, log-uniform; quick: at most 20,000).
pub fn family(b: &ManyLightsBench) -> Vec<ManyLightScene> {
    let log_uniform = |scene: u64, what: u64, lo: f64, hi: f64| {
        (lo.ln() + draw(b.seed, scene + 1000, 0, what) as f64 * (hi.ln() - lo.ln())).exp().round() as usize
    };
    let mut scenes = vec![quad_scene(0, 0, 2000)];
    for s in 1..=b.scenes as u64 {
        scenes.push(if s % 3 == 0 {
            let count = log_uniform(s, 1, 9.0, 40.0);
            let triangles = log_uniform(s, 2, 1000.0, b.max_quads());
            mesh_scene(b.seed, s, count, triangles)
        } else {
            quad_scene(b.seed, s, log_uniform(s, 3, 100.0, b.max_quads()))
        });
    }
    scenes
}

/// The pixels graded: those whose centre and corners, and their neighbours' centres and corners,
/// all see a surface that does not emit. A pixel that sees an emitter, or the empty background
/// where the family's lights are seen (they hang above the eye, the stage lies below it), gets
/// its value from how much of it the emitter covers: one camera sample in 16 on a sliver of a
/// distant quad reads L/16 where the reference reads 0, the same error under every sampler.
fn graded_pixels(world: &World) -> Vec<bool> {
    let (w, h) = (world.camera.width() as i64, world.camera.height() as i64);
    let mut tracer = world.tracer();
    let mut covered = |x: f32, y: f32| {
        tracer
            .intersect(&world.camera.ray(Vec2::new(x, y)), Coherence::Coherent)
            .is_none_or(|hit| hit.emitted != Vec3::ZERO)
    };
    let ungraded: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            [(0.5, 0.5), (0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].iter().any(|(dx, dy)| covered(x + dx, y + dy))
        })
        .collect();
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            !(-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    (0..w).contains(&nx) && (0..h).contains(&ny) && ungraded[(ny * w + nx) as usize]
                })
            })
        })
        .collect()
}

/// One sampler's render of one scene.
#[derive(Clone, Copy, Debug)]
pub struct ArmFigures {
    pub seconds: f64,
    pub rel_mse: f64,
}

impl ArmFigures {
    /// 1 / (relMSE × time).
    pub fn efficiency(&self) -> f64 {
        1.0 / (self.rel_mse * self.seconds)
    }
}

/// One scene's measurement.
pub struct ManyLightRow {
    pub name: String,
    pub lights: usize,
    /// What `auto` ran.
    pub auto_runs: LightSamplerKind,
    /// In the order of `ARMS`.
    pub arms: [ArmFigures; 4],
    /// Share of the pixels graded.
    pub graded: f64,
}

impl ManyLightRow {
    /// `auto`'s efficiency over the better of `exhaustive` and `bvh`.
    pub fn auto_over_best(&self) -> f64 {
        self.arms[2].efficiency() / self.arms[0].efficiency().max(self.arms[1].efficiency())
    }
    /// `bvh`'s efficiency over `exhaustive`'s.
    pub fn bvh_over_exhaustive(&self) -> f64 {
        self.arms[1].efficiency() / self.arms[0].efficiency()
    }
}

/// Renders one scene with every arm.
pub fn measure(b: &ManyLightsBench, scene: &ManyLightScene) -> Result<ManyLightRow, BenchError> {
    let (w, h) = b.size();
    let (_device, mut world) = build_world(&scene.desc, &scene.name, w, h)?;
    let direct = integrator::create(IntegratorKind::Direct, &scene.desc.integrator, &[])?.integrator;
    let opts = |spp: u32, seed: u32| RenderOptions {
        spp,
        threads: b.threads,
        sampler: Sampler { seed, ..Sampler::default() },
        ..Default::default()
    };
    let reference_spp = b.reference_spp();
    let file = format!("many_lights_{w}x{h}_direct{reference_spp}_{:016x}.exr", world.scene_fingerprint);
    world.lights.set_kind(LightSamplerKind::Bvh);
    let dir = crate::dirs::work("bench-references");
    let reference =
        cached(Some(&dir), &file, (w, h), || Ok(direct.render(&world, &opts(reference_spp, REFERENCE_SEED))?.film))?;
    let mask = graded_pixels(&world);
    world.lights.set_kind(LightSamplerKind::Auto);
    let auto_runs = world.lights.effective_kind();
    let renders = fastest_in_turns(&ARMS, b.repeats(), f64::INFINITY, |&kind| {
        world.lights.set_kind(kind);
        let out = direct.render(&world, &opts(SPP, 0))?;
        Ok((out.seconds, out.film))
    })?;
    let renders = pool_auto_with_its_arm(renders, auto_runs);
    let mut arms = [ArmFigures { seconds: 0.0, rel_mse: 0.0 }; 4];
    let images = crate::dirs::work("many-lights");
    let _ = std::fs::create_dir_all(&images);
    for ((arm, (seconds, film)), kind) in arms.iter_mut().zip(renders).zip(ARMS) {
        // Kept for a look (overwritten by the next run of the same scene).
        let _ = film.write_exr(&images.join(format!("{:016x}_{}.exr", world.scene_fingerprint, kind.name())));
        *arm = ArmFigures { seconds, rel_mse: compare(&film.pixels, &reference.pixels, Some(&mask)).rel_mse };
    }
    let graded = mask.iter().filter(|&&k| k).count() as f64 / mask.len() as f64;
    Ok(ManyLightRow { name: scene.name.clone(), lights: world.lights.lights.len(), auto_runs, arms, graded })
}

/// `auto` renders with the sampler it runs, so its image is that arm's bit for bit, and their
/// two fastest times are two readings of the same work (apart, they differ by the machine's
/// noise alone, ±10 % here): where the images are identical, both arms get the faster of the
/// two. Where they differ (a bug), both keep their own times.
fn pool_auto_with_its_arm(mut renders: Vec<(f64, Film)>, auto_runs: LightSamplerKind) -> Vec<(f64, Film)> {
    let auto = ARMS.iter().position(|&k| k == LightSamplerKind::Auto);
    let runs = ARMS.iter().position(|&k| k == auto_runs);
    if let (Some(a), Some(r)) = (auto, runs) {
        let same = renders[a].1.pixels.len() == renders[r].1.pixels.len()
            && renders[a]
                .1
                .pixels
                .iter()
                .zip(&renders[r].1.pixels)
                .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits));
        if same {
            let fastest = renders[a].0.min(renders[r].0);
            (renders[a].0, renders[r].0) = (fastest, fastest);
        }
    }
    renders
}

/// Runs the family and returns its Markdown table, worst case last.
pub fn many_lights_table(b: &ManyLightsBench) -> Result<String, BenchError> {
    let threads = irrgrad::exec::thread_pool(b.threads).map(|p| p.current_num_threads()).unwrap_or(1);
    let b = ManyLightsBench { threads, ..b.clone() };
    let scenes = family(&b);
    let mut rows = Vec::new();
    for (i, scene) in scenes.iter().enumerate() {
        eprintln!("many lights {}/{}: {}", i + 1, scenes.len(), scene.name);
        rows.push(measure(&b, scene)?);
    }
    let (w, h) = b.size();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "irrgrad bench --many-lights: family of seed {} ({} scenes, {threads} threads{}), direct light {w}×{h} at {SPP} spp \
         against {} spp (own seed), pixels that see an emitter or the background and their neighbours masked; time s / relMSE / efficiency 1/(relMSE·s)\n",
        b.seed,
        rows.len(),
        if b.quick { ", quick" } else { "" },
        b.reference_spp()
    );
    let mut header = "| scene | lights | graded |".to_string();
    let mut rule = "|---|---|---|".to_string();
    for kind in ARMS {
        let _ = write!(header, " {} |", kind.name());
        rule.push_str("---|");
    }
    let _ = writeln!(s, "{header} auto runs | auto ÷ best | bvh ÷ exhaustive |\n{rule}---|---|---|");
    for r in &rows {
        let _ = write!(s, "| {} | {} | {:.0} % |", r.name, r.lights, 100.0 * r.graded);
        for a in &r.arms {
            let _ = write!(s, " {:.3} / {:.4} / {:.1} |", a.seconds, a.rel_mse, a.efficiency());
        }
        let _ = writeln!(s, " {} | {:.2} | {:.2} |", r.auto_runs.name(), r.auto_over_best(), r.bvh_over_exhaustive());
    }
    if let Some(worst) = rows.iter().min_by(|a, b| a.auto_over_best().total_cmp(&b.auto_over_best())) {
        let _ = writeln!(s, "\nworst auto ÷ best: {:.2} ({}); target ≥ 1", worst.auto_over_best(), worst.name);
    }
    if let Some(fixed) = rows.first() {
        let over = fixed.arms[2].efficiency() / fixed.arms[0].efficiency();
        let _ = writeln!(s, "auto ÷ exhaustive at {}: {over:.2}; target ≥ 1.5", fixed.name);
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_family_is_a_function_of_its_seed_and_starts_with_the_fixed_scene() {
        let b = ManyLightsBench { seed: 1, scenes: 6, quick: true, threads: 1 };
        let names = |b: &ManyLightsBench| family(b).into_iter().map(|s| s.name).collect::<Vec<_>>();
        assert_eq!(names(&b), names(&b));
        assert_eq!(names(&b)[0], "2000 quads");
        assert_ne!(names(&b), names(&ManyLightsBench { seed: 2, ..b.clone() }));
    }

    /// Graded pixels see a surface that does not emit, as do their neighbours; the pixels that
    /// see the background above the horizon (where the family's lights hang) are left out.
    #[test]
    fn graded_pixels_see_a_non_emitting_surface_and_the_background_is_left_out() {
        let scene = quad_scene(0, 0, 2000);
        let (w, h) = (48u32, 36u32);
        let (_device, world) = build_world(&scene.desc, &scene.name, w, h).unwrap();
        let graded = graded_pixels(&world);
        let mut tracer = world.tracer();
        let mut sees = |x: u32, y: u32| {
            let ray = world.camera.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            tracer.intersect(&ray, Coherence::Coherent).map(|hit| hit.emitted != Vec3::ZERO)
        };
        let (mut background, mut kept) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                let seen = sees(x, y);
                if graded[(y * w + x) as usize] {
                    kept += 1;
                    assert_eq!(seen, Some(false), "graded pixel ({x}, {y}) sees an emitter or the background");
                } else if seen.is_none() {
                    background += 1;
                }
            }
        }
        assert!(background > 0, "the case needs pixels that see the background");
        assert!(kept > (w * h) as usize / 2, "most of the stage is graded ({kept} pixels)");
    }

    /// `auto` and the arm it runs share the faster time only where their images agree bit for bit.
    #[test]
    fn auto_shares_the_faster_time_only_with_an_identical_image() {
        let film = |v: f32| {
            let mut f = Film::new(2, 1);
            f.pixels.iter_mut().for_each(|p| *p = Vec3::splat(v));
            f
        };
        let renders = || vec![(0.5, film(1.0)), (0.4, film(2.0)), (0.3, film(2.0)), (0.1, film(3.0))];
        let times = |r: Vec<(f64, Film)>| r.into_iter().map(|(t, _)| t).collect::<Vec<_>>();
        // `auto` (third) ran the BVH (second): both take 0.3; the others keep theirs.
        assert_eq!(times(pool_auto_with_its_arm(renders(), LightSamplerKind::Bvh)), [0.5, 0.3, 0.3, 0.1]);
        // Named as running the exhaustive sampler, whose image differs: nothing is shared.
        assert_eq!(times(pool_auto_with_its_arm(renders(), LightSamplerKind::Exhaustive)), [0.5, 0.4, 0.3, 0.1]);
    }

    #[test]
    fn meshes_emit_outwards_and_downwards() {
        let normal = |m: &TriangleMesh, t: usize| {
            let [a, b, c] = m.indices[t].map(|i| m.positions[i as usize]);
            ((b - a).cross(c - a).normalize(), (a + b + c) / 3.0)
        };
        let sphere = uv_sphere(Vec3::new(1.0, 2.0, 0.0), 0.5, 400);
        for t in 0..sphere.indices.len() {
            let (n, at) = normal(&sphere, t);
            assert!(n.dot(at - Vec3::new(1.0, 2.0, 0.0)) > 0.0, "triangle {t}");
        }
        let patch = ceiling_patch(Vec3::new(0.0, 3.0, 0.0), 0.5, 200, 1.0);
        assert!((0..patch.indices.len()).all(|t| normal(&patch, t).0.y < 0.0));
    }
}
