//! Gather rays through irrgrad and through bare Embree calls on the same scene: how far the
//! cache's gathers are from Embree's own speed.
//!
//! The irrgrad arm traces whole gathers ([`gather_at`]: directions, first hits, their surface
//! shading, the direct light's shadow rays, the record's samples). The raw arm sends the same
//! gather directions from the same points through bare [`Scene::intersect`] calls and, from
//! each hit, one bare [`Scene::occluded`] call towards every light the hit sees: Embree's cost
//! of those rays with nothing around it (and the world's test of its few spheres, which are
//! not in its Embree scene: [`World::few_spheres`]). A third arm traces the same rays as Embree's packets
//! of eight (a record's gather rays together, then their shadow rays): what Embree's packet
//! API would reach on them.
use super::cache::BenchSettings;
use super::fastest_in_turns;
use super::BenchError;
use super::Measurement;
use glam::{Vec2, Vec3};
use irrgrad::cache::gather::GatherPlan;
use irrgrad::embree::{Coherence, Device, Ray, Scene};
use irrgrad::integrator::irradiance_cache::gather_at;
use irrgrad::world::{SurfaceHit, World};
use std::time::Instant;

/// Records whose gathers are timed: the camera hits of a `side` × `side` grid of pixels.
fn gather_points(world: &World, side: u32) -> Vec<SurfaceHit> {
    let (w, h) = (world.camera.width() as f32, world.camera.height() as f32);
    let mut tracer = world.tracer();
    (0..side * side)
        .filter_map(|i| {
            let raster =
                Vec2::new(((i % side) as f32 + 0.5) * w / side as f32, ((i / side) as f32 + 0.5) * h / side as f32);
            tracer.intersect(&world.camera.ray(raster), Coherence::Coherent)
        })
        .filter(|hit| hit.reflectance != glam::Vec3::ZERO)
        .collect()
}

/// The raw arm: the gather directions of `plans` at `points` through bare calls; returns the
/// rays traced.
fn raw_gathers(world: &World, scene: &Scene, points: &[SurfaceHit], plans: &[GatherPlan]) -> u64 {
    let mut rays = 0u64;
    for (hit, plan) in points.iter().zip(plans) {
        for i in 0..plan.count() {
            let (w, _) = plan.direction(i);
            if w.dot(hit.geometric_normal) <= 0.0 {
                continue;
            }
            let ray = Ray::new(hit.spawn(w), w);
            rays += 1;
            let first = scene.intersect(&ray, Coherence::Incoherent).map(|h| h.t);
            let Some(t) = nearer_sphere(world, &ray, first) else { continue };
            let p = ray.origin + ray.direction * t;
            for shadow in shadow_rays(world, p) {
                rays += 1;
                std::hint::black_box(
                    world.few_spheres().occludes(&shadow) || scene.occluded(&shadow, Coherence::Incoherent),
                );
            }
        }
    }
    rays
}

/// The raw arms' shadow rays from `p`: one to each light that reaches it, at the light's
/// sample (½, ½).
fn shadow_rays<'w>(world: &'w World, p: Vec3) -> impl Iterator<Item = Ray> + 'w {
    world.lights.lights.iter().filter_map(move |light| {
        let l = light.sample(p, Vec2::splat(0.5))?;
        let tfar = if l.distance.is_finite() { l.distance * (1.0 - 1e-4) } else { f32::INFINITY };
        Some(Ray::segment(p, l.direction, 1e-4, tfar))
    })
}

/// The hit distance along `ray` given Embree's `t`: a nearer sphere's where the world tests
/// its few spheres itself (they are not in its Embree scene), so both raw arms see the scene
/// the tracer sees.
fn nearer_sphere(world: &World, ray: &Ray, t: Option<f32>) -> Option<f32> {
    match world.few_spheres().closest(ray, t.unwrap_or(ray.tfar)) {
        Some((ts, _)) => Some(ts),
        None => t,
    }
}

/// The raw arm in Embree's packets: per record, its gather rays as packets of `lanes` (8 or
/// 16 directions from the record's point at a time), then the shadow rays of their hits as
/// `rtcOccluded8` packets; the same rays as [`raw_gathers`]. Returns the rays traced.
fn raw_gather_packets(world: &World, scene: &Scene, points: &[SurfaceHit], plans: &[GatherPlan], lanes: usize) -> u64 {
    let mut rays = 0u64;
    let (mut gather, mut shadow) = (Vec::new(), Vec::new());
    for (hit, plan) in points.iter().zip(plans) {
        gather.clear();
        shadow.clear();
        gather.extend(
            (0..plan.count())
                .map(|i| plan.direction(i).0)
                .filter(|w| w.dot(hit.geometric_normal) > 0.0)
                .map(|w| Ray::new(hit.spawn(w), w)),
        );
        for (ray, t) in gather.iter().zip(scene.hit_distances_raw(&gather, lanes, Coherence::Incoherent)) {
            let Some(t) = nearer_sphere(world, ray, t) else { continue };
            let p = ray.origin + ray.direction * t;
            shadow.extend(shadow_rays(world, p));
        }
        rays += (gather.len() + shadow.len()) as u64;
        shadow.retain(|r| !world.few_spheres().occludes(r));
        std::hint::black_box(scene.count_occluded_raw8(&shadow, Coherence::Incoherent));
    }
    rays
}

/// Rows `gather/irrgrad_mrays_per_second`, `gather/raw_embree_mrays_per_second` and the bare
/// arms in packets of eight and sixteen first hits (one thread each, the arms timed in turns,
/// fastest of `b.repeats`), and irrgrad's ratio to the one-ray arm
/// (`gather/irrgrad_over_raw_embree`) and to the sixteen-ray arm, whose packets are the ones
/// irrgrad's gathers trace, for `b`'s scene and cache settings.
pub fn gather_rays_bench(b: &BenchSettings) -> Result<Vec<Measurement>, BenchError> {
    let device = Device::new("")?;
    let world = b.world(&device)?;
    let s = &b.cache;
    let points = gather_points(&world, 24);
    if points.is_empty() {
        return Err(BenchError::Missing("camera hits for the gathers"));
    }
    let key = |k: usize| irrgrad::cache::gather::gather_key(k as u64, 0);
    let plans: Vec<GatherPlan> = points
        .iter()
        .enumerate()
        .map(|(k, hit)| GatherPlan::new(hit.normal, s.hemisphere, s.gather_rays, key(k)))
        .collect();
    #[derive(Clone, Copy)]
    enum Arm {
        Irrgrad,
        Raw,
        RawPackets(usize),
    }
    let arms = [Arm::Irrgrad, Arm::Raw, Arm::RawPackets(8), Arm::RawPackets(16)];
    let results = fastest_in_turns(&arms, b.repeats.max(3), f64::INFINITY, |arm| {
        let start = Instant::now();
        let rays = match arm {
            Arm::Irrgrad => points
                .iter()
                .enumerate()
                .map(|(k, hit)| gather_at(&world, hit, s.hemisphere, s.gather_rays, s.bounces, key(k)).rays_traced)
                .sum(),
            Arm::Raw => raw_gathers(&world, world.embree_scene(), &points, &plans),
            Arm::RawPackets(lanes) => raw_gather_packets(&world, world.embree_scene(), &points, &plans, *lanes),
        };
        Ok((start.elapsed().as_secs_f64(), rays))
    })?;
    let rate = |(seconds, rays): (f64, u64)| rays as f64 / seconds.max(1e-9) / 1e6;
    let (irrgrad, raw, packets8, packets16) = (rate(results[0]), rate(results[1]), rate(results[2]), rate(results[3]));
    Ok(vec![
        Measurement::new("gather/irrgrad_mrays_per_second", irrgrad, "Mrays/s"),
        Measurement::new("gather/raw_embree_mrays_per_second", raw, "Mrays/s"),
        Measurement::new("gather/raw_embree_packets8_mrays_per_second", packets8, "Mrays/s"),
        Measurement::new("gather/raw_embree_packets16_mrays_per_second", packets16, "Mrays/s"),
        Measurement::new("gather/irrgrad_over_raw_embree", irrgrad / raw, "ratio"),
        Measurement::new("gather/irrgrad_over_raw_embree_packets16", irrgrad / packets16, "ratio"),
    ])
}

/// `irrgrad bench --gathers`: the gather rows on the write-up scene (at quick sizes unless
/// `!quick`) as a table.
pub fn gather_table(quick: bool) -> Result<String, BenchError> {
    let b = if quick { BenchSettings::quick() } else { BenchSettings::default() };
    let scene = format!("writeup.pbrt, {} gather rays", b.cache.gather_rays);
    let rows: Vec<super::Row> = gather_rays_bench(&b)?.into_iter().map(|m| m.in_scene(&scene)).collect();
    Ok(super::table(&rows))
}
