//! Where a record made at a miss would be reused little (docs/irradiance-caching.md §3.9,
//! §3.10): the signs that send a miss to the pilot gather, to a blend of its refused
//! neighbours or to a few bounce rays. Each depends only on the cache the lookup saw and on
//! the miss's own pixel, so every machine of a farm decides alike (§4.6).
use super::gather::Counters;
use super::samples::{CameraHit, LayeredCache};
use crate::cache::{CacheSettings, LookupScratch};
use crate::embree::Coherence;
use crate::world::World;
use glam::{Vec2, Vec3};

/// Refused records within the minimum spacing that §3.10's first sign needs.
const SUB_PIXEL_REFUSED: u32 = 2;

/// Validity radius a·R_raw, in pixels, below which a refused record counts as sub-pixel for
/// §3.10's first sign (1: the write-up scene's images stay as they were; at 2 its records
/// begin to change, at 4 its error grows by 1.5 %, for 3 % and 5 % fewer rays on the dense row).
const SUB_PIXEL_RECORD: f32 = 1.0;

/// What §3.10 predicts at a miss about a record made there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reuse {
    /// No sign fired: gather a record (§3.9 decides how many rays).
    Expected,
    /// Sign 1: the lookup refused at least 2 records within their minimum spacing (§3.8,
    /// §3.9 sign 1) and every one of them is a sub-pixel record — its unclamped radius below
    /// 1 / `min-pixel-spacing` of its lower clamp, i.e. a·R_raw under a pixel where the screen
    /// clamp set R_min. The region's records are not reused and a new one would not be either;
    /// the refused ones are blended as the spacing bound would, below its count (§3.10).
    SubPixelNeighbours,
    /// Sign 2: the camera samples of the miss's own pixel (at least 3 needing irradiance) fail
    /// Ward's normal test against each other pairwise, √(1 − n_j·n_k) ≥ a (or face apart): the
    /// surface turns by more than the test allows inside one pixel, so no record here could
    /// serve even its own pixel's other samples. Creases and box edges (two groups of
    /// agreeing samples) do not count. Estimated from bounce rays.
    TurningPixel,
}

/// §3.10's prediction at a miss ([`Reuse`]), from the cache the lookup saw and the pixel's
/// samples (`pixel`) alone.
pub fn predict_reuse(
    settings: &CacheSettings,
    layers: LayeredCache,
    scratch: &LookupScratch,
    pixel: &[CameraHit],
) -> Reuse {
    if settings.fallback_rays == 0 || !settings.interpolate || settings.spacing_bound == 0 {
        return Reuse::Expected;
    }
    let LayeredCache { cache, overlay } = layers;
    let p_min = settings.min_pixel_spacing;
    let mut refused = scratch.refused_records();
    if scratch.refused_within_spacing() >= SUB_PIXEL_REFUSED {
        let sub_pixel = |id: u32| {
            let r = cache.layered_record(overlay, id);
            r.raw_radius * p_min < SUB_PIXEL_RECORD * r.min_radius
        };
        if refused.all(sub_pixel) {
            return Reuse::SubPixelNeighbours;
        }
    }
    if normals_disagree(&pixel_normals(pixel), settings.max_error) {
        Reuse::TurningPixel
    } else {
        Reuse::Expected
    }
}

/// The shading normals of the samples of `pixel` that need irradiance.
fn pixel_normals(pixel: &[CameraHit]) -> Vec<Vec3> {
    pixel.iter().filter_map(|s| s.needs_irradiance()).map(|h| h.normal).collect()
}

/// §3.10 sign 2: at least 3 normals, every pair failing Ward's normal test at threshold `a`,
/// √(1 − n_j·n_k) > a ⇔ n_j·n_k < 1 − a².
fn normals_disagree(normals: &[Vec3], a: f32) -> bool {
    normals.len() >= 3
        && normals.iter().enumerate().all(|(j, nj)| normals[j + 1..].iter().all(|nk| fails_normal_test(*nj, *nk, a)))
}

/// Ward's normal test fails between unit normals `n` and `m` at threshold `a` (§3.1):
/// √(1 − n·m) > a ⇔ n·m < 1 − a².
pub(super) fn fails_normal_test(n: Vec3, m: Vec3, a: f32) -> bool {
    n.dot(m) < 1.0 - a * a
}

/// §3.10's weaker sign, which asks for §3.9's pilot (not the fallback) at a miss where no
/// record was refused: some pair of normals less than 60° apart fails the normal test (the
/// surface turns inside the pixel; box edges and other creases beyond 60° do not count).
fn normals_turn(normals: &[Vec3], a: f32) -> bool {
    let limit = 1.0 - a * a;
    normals.iter().enumerate().any(|(j, nj)| {
        normals[j + 1..].iter().any(|nk| {
            let c = nj.dot(*nk);
            c > 0.5 && c < limit
        })
    })
}

/// Half-width, in probes, of [`crowded_window`]'s grid (1: 3 × 3 probes).
const CROWD_HALF_WIDTH: i32 = 1;

/// Pixels between [`crowded_window`]'s probes (2: 3 × 3 probes span 5 × 5 pixels).
const CROWD_STRIDE: f32 = 2.0;

/// Distinct surfaces among the probes that mark a crowded window. 4: on the write-up scene a
/// window meets at most 3 (a box, the floor and a wall), and its images do not change; on the
/// dense instanced row, 3 changes the write-up's records and gains 5 % more rays.
const CROWDED_SURFACES: usize = 4;

/// §3.9 sign 3: whether the window of 5 × 5 pixels around the pixel of camera sample `raster`
/// holds at least [`CROWDED_SURFACES`] different surfaces (objects or instances), seen by
/// primary rays through a 3 × 3 grid of pixel centres 2 pixels apart. Separate objects that
/// small are smaller than the minimum spacing, so a record among them will serve few samples;
/// the sign asks for §3.9's pilot where no record was refused yet (an empty neighbourhood,
/// as in psr's first passes). A function of the pixel alone; off with `--footprint-rays 0`.
pub fn crowded_window(world: &World, settings: &CacheSettings, raster: Vec2, counters: &mut Counters) -> bool {
    if settings.footprint_rays == 0 || settings.spacing_bound == 0 {
        return false;
    }
    let mut tracer = world.tracer();
    let corner = raster.floor() + Vec2::splat(0.5);
    let mut surfaces = Vec::with_capacity(9);
    for dy in -CROWD_HALF_WIDTH..=CROWD_HALF_WIDTH {
        for dx in -CROWD_HALF_WIDTH..=CROWD_HALF_WIDTH {
            let ray = world.camera.ray(corner + Vec2::new(dx as f32, dy as f32) * CROWD_STRIDE);
            if let Some(hit) = tracer.intersect(&ray, Coherence::Coherent) {
                if !surfaces.contains(&hit.surface_id) {
                    surfaces.push(hit.surface_id);
                }
            }
        }
    }
    counters.gather_traced += tracer.rays;
    let crowded = surfaces.len() >= CROWDED_SURFACES;
    counters.crowded += crowded as u64;
    crowded
}

/// [`normals_turn`] for the samples of `pixel` (false with the fallback off, so that
/// `fallback-rays 0` is the cache of §3.9 exactly).
pub fn pixel_surface_turns(settings: &CacheSettings, pixel: &[CameraHit]) -> bool {
    settings.fallback_rays > 0 && normals_turn(&pixel_normals(pixel), settings.max_error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_normals_predict_no_reuse_only_when_every_pair_disagrees() {
        let a = 0.1;
        let tilt = |deg: f32, phi: f32| {
            let (t, p) = (deg.to_radians(), phi.to_radians());
            Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
        };
        // Four facets 20° apart in different directions (√(1 − cos 20°) ≈ 0.25 > a): no reuse.
        let facets = [tilt(20.0, 0.0), tilt(20.0, 90.0), tilt(20.0, 180.0), tilt(20.0, 270.0)];
        assert!(normals_disagree(&facets, a) && normals_turn(&facets, a));
        // Two samples are not enough; a pair within the test (5° apart, 0.06 < a) agrees.
        assert!(!normals_disagree(&facets[..2], a));
        let agreeing = [Vec3::Z, tilt(5.0, 0.0), tilt(20.0, 180.0)];
        assert!(!normals_disagree(&agreeing, a));
        // A box edge: two faces at 90°, two samples each, is no sign at all.
        let edge = [Vec3::Z, Vec3::Z, Vec3::X, Vec3::X];
        assert!(!normals_disagree(&edge, a) && !normals_turn(&edge, a));
        // A flat pixel neither.
        assert!(!normals_disagree(&[Vec3::Z; 4], a) && !normals_turn(&[Vec3::Z; 4], a));
    }

    /// §3.10 sign 1 at a miss beside two refused records (normals 30° off, within a·R_min) whose
    /// unclamped radii are `subpixel` pixels of validity radius where the screen clamp set R_min.
    fn sign_one_fires(subpixel: f32, footprint_pixels: f32) -> bool {
        use crate::cache::{LookupParams, Record};
        let s = CacheSettings { footprint_pixels, ..CacheSettings::default() };
        let mut cache = crate::cache::Cache::new((Vec3::splat(-1.0), Vec3::splat(1.0)), s.max_error, false);
        let (t, min_radius) = (30f32.to_radians(), 1.0);
        for sign in [1.0, -1.0] {
            cache.insert(Record {
                id: 0,
                position: Vec3::new(0.02 * sign, 0.0, 0.0),
                normal: Vec3::new(-sign * t.sin(), 0.0, t.cos()),
                irradiance: Vec3::ONE,
                rotational_gradient: [Vec3::ZERO; 3],
                translational_gradient: [Vec3::ZERO; 3],
                radius: min_radius,
                raw_radius: min_radius * subpixel / s.min_pixel_spacing,
                min_radius,
                max_radius: f32::INFINITY,
                axis: Vec3::ZERO,
                minor_radius: 0.0,
            });
        }
        let mut scratch = LookupScratch::default();
        assert!(cache.interpolate(Vec3::ZERO, Vec3::Z, &LookupParams::new(&s), &mut scratch).is_none());
        assert_eq!(scratch.refused_within_spacing(), 2);
        predict_reuse(&s, LayeredCache { cache: &cache, overlay: None }, &scratch, &[]) == Reuse::SubPixelNeighbours
    }

    #[test]
    fn the_sub_pixel_sign_stays_at_one_pixel_whatever_the_footprint_threshold() {
        for footprint_pixels in [1.0, 4.0] {
            assert!(sign_one_fires(0.9, footprint_pixels), "0.9 px at --footprint-pixels {footprint_pixels}");
            // At ½·footprint-pixels (the rule before §3.9's 4-pixel default) 1.5 px would fire at 4.
            assert!(!sign_one_fires(1.5, footprint_pixels), "1.5 px at --footprint-pixels {footprint_pixels}");
        }
    }

    /// A 64² view straight down at the plane y = 0 over [−1, 1]² (one pixel ≈ 0.03 wide) holding
    /// `tiles` × `tiles` separate square shapes that fill their cells, `gap` of each cell left empty.
    fn tiled_world(tiles: usize, gap: f32) -> (crate::embree::Device, World) {
        use crate::scene::{CameraDesc, Geometry, Shape, TriangleMesh};
        let cell = 2.0 / tiles as f32;
        let shapes = (0..tiles * tiles)
            .map(|i| {
                let (x0, z0) = (-1.0 + (i % tiles) as f32 * cell, -1.0 + (i / tiles) as f32 * cell);
                let (x1, z1) = (x0 + cell * (1.0 - gap), z0 + cell * (1.0 - gap));
                let mesh = TriangleMesh {
                    positions: vec![
                        Vec3::new(x0, 0.0, z0),
                        Vec3::new(x1, 0.0, z0),
                        Vec3::new(x1, 0.0, z1),
                        Vec3::new(x0, 0.0, z1),
                    ],
                    indices: vec![[0, 2, 1], [0, 3, 2]],
                    ..Default::default()
                };
                Shape { geometry: Geometry::Triangles(mesh), material: 0, emission: None, alpha: None }
            })
            .collect();
        let eye = Vec3::new(0.0, 2.0, 0.0);
        let desc = crate::scene::SceneDescription {
            camera: CameraDesc {
                world_from_camera: irrgrad_math::transform::look_at(eye, Vec3::ZERO, Vec3::Z).inverse(),
                fov_degrees: 53.13,
                ..Default::default()
            },
            materials: vec![crate::scene::Material::default()],
            shapes,
            ..Default::default()
        };
        World::for_test(&desc, 64, 64)
    }

    #[test]
    fn a_window_of_many_small_objects_is_crowded_and_one_of_few_is_not() {
        let settings = CacheSettings::default();
        let centre = Vec2::new(36.3, 35.7);
        let crowded = |tiles: usize| {
            let (_device, world) = tiled_world(tiles, 0.0);
            let mut counters = Counters::default();
            let answer = crowded_window(&world, &settings, centre, &mut counters);
            assert_eq!(counters.gather_traced, 9, "3 × 3 probes");
            answer
        };
        // 32 × 32 tiles: 2 pixels each, so 3 × 3 probes 2 pixels apart meet 9 objects.
        assert!(crowded(32));
        // 8 × 8 tiles: 8 pixels each; pixels 34–38 lie in one tile.
        assert!(!crowded(8));
        assert!(!crowded(1));
        // Off with §3.9 off.
        let (_device, world) = tiled_world(32, 0.0);
        let off = CacheSettings { footprint_rays: 0, ..CacheSettings::default() };
        assert!(!crowded_window(&world, &off, centre, &mut Counters::default()));
    }
}
