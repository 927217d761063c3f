//! Adaptive pixel sampling, the one piece both pixel drivers use (the per-pixel driver of
//! [`crate::exec::render_pixels`] through [`render_pixels`], and the irradiance cache's camera
//! samples): which pixels are edge, outline and penumbra pixels ([`EdgeMask`], from corner
//! rays), how many camera samples each pixel takes and what its samples add ([`PixelPlan`]),
//! the outline correction of the emission a pixel sees ([`outline_correction`]), the extra
//! positions of an edge pixel's direct part ([`AdaptiveSampling::edge_direct_lighting`]), and
//! the per-pixel state next-event estimation is passed ([`PixelState`], opened and closed per
//! pixel as the driver's [`Refinements`] say). Models: pbrt-v4's `EvaluatePixelSample`,
//! Mitsuba's `adaptive`.
//!
//! Edge pixels: where a silhouette, a crease or an emitter's outline crosses a pixel, decided
//! from geometry alone (docs/light-sampling.md, "Edges").
//!
//! A camera ray is traced through every pixel *corner* (integer raster positions); a pixel is
//! *raw-edge* when its four corners' first hits disagree: one hits and one misses, or they are
//! different surfaces, or their shading normals differ by more than [`CREASE_COS`], or one
//! corner's point lies off the other's tangent plane by more than [`PLANE_PIXELS`] pixel
//! footprints (a silhouette against a parallel wall), or their albedos differ (a material
//! boundary). It is an *outline* pixel when the emission the corners see differs, or a
//! neighbour's do (an outline along a row of corners, or a strip thinner than a pixel, leaves
//! pixels whose own corners agree).
//!
//! An edge pixel takes `edge_samples` camera samples instead of `spp` (a multiple of `spp`,
//! stratified together: under Sobol the first `spp` are the pixel's usual ones). A raw-edge
//! pixel is an edge pixel only if at most [`DENSE_EDGES`] of the 5 × 5 pixels around it are
//! raw-edge: a silhouette is a line one or two pixels wide there, while geometry finer than the
//! pixels (a carpet of instances, foliage) flags nearly all 25 and keeps its `spp` — such an
//! image would otherwise pay the multiple everywhere. Every test reads the corner rays only,
//! never a random sample's value, so the pixel's estimate stays unbiased; and a pixel's flags
//! depend on the corners within two pixels of it alone, so they are the same for any thread
//! count and any tile split.
use super::next_event::camera_direct_lighting_times;
pub use super::pixel_state::PixelState;
use super::transport::{follow_chain, ChainDepth};
use crate::embree::Coherence;
use crate::exec::{
    self, camera_ray, camera_sample_of, Pixel, PixelEstimator, PixelJob, PixelRun, PixelSample, ThreadError,
};
use crate::light::LightSamplerKind;
use crate::pixel_filter::PixelFilter;
use crate::tile::PixelBounds;
use crate::world::{SurfaceHit, Tracer, World};
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::{Sampler, Stream};
use irrgrad_math::settings::{Kind, Spec};
use rayon::prelude::*;

/// Shading normals of two corners closer than this cosine (≈ 25°) are one smooth surface.
pub const CREASE_COS: f32 = 0.9;

/// A corner this many pixel footprints off the other's tangent plane is behind a silhouette.
pub const PLANE_PIXELS: f32 = 2.0;

/// Largest relative albedo difference (of the larger) two corners of one material may have.
pub const ALBEDO_TOLERANCE: f32 = 0.1;

/// Raw-edge pixels in the 5 × 5 around a pixel above which it counts as dense geometry.
pub const DENSE_EDGES: u32 = 12;

/// Pixels the neighbourhood test reaches on each side.
const REACH: u32 = 2;

/// What the first hit of a corner ray says about the surface there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corner {
    pub position: Vec3,
    pub normal: Vec3,
    pub albedo: Vec3,
    pub emitted: Vec3,
    pub surface_id: u64,
    /// One pixel's footprint at the hit's distance (world units).
    pub footprint: f32,
    /// Which corners of the quad lights the point sees (bit 4·light + corner; lights sampled
    /// every one, the first [`PENUMBRA_LIGHTS`] of them), for the penumbra test.
    pub sees: u32,
}

impl Corner {
    fn of(world: &World, hit: &SurfaceHit) -> Corner {
        Corner {
            position: hit.position,
            normal: hit.normal,
            albedo: hit.reflectance,
            emitted: hit.emitted,
            surface_id: hit.surface_id,
            footprint: world.camera.pixel_footprint(hit.distance),
            sees: 0,
        }
    }
}

/// The first hit of the camera ray through raster position `raster` (a pixel corner).
pub fn corner(world: &World, raster: Vec2) -> Option<Corner> {
    let mut tracer = world.tracer();
    corner_with(&mut tracer, raster)
}

fn corner_with(tracer: &mut Tracer, raster: Vec2) -> Option<Corner> {
    let ray = tracer.world.camera.ray(raster);
    let hit = tracer.intersect(&ray, Coherence::Coherent)?;
    let mut corner = Corner::of(tracer.world, &hit);
    corner.sees = light_corners_seen(tracer, &hit);
    Some(corner)
}

/// Quad lights whose corners the penumbra test shadow-tests (4 rays each per pixel corner).
pub const PENUMBRA_LIGHTS: usize = 8;

/// Where a corner ray's hit sees each corner of the quad lights (module doc): bit 4·i + k for
/// corner k of quad light i (corners pulled 1 % towards the centre, so the light's own edges
/// do not graze; none behind a one-sided light), when the scene samples every light (≤ 8) and
/// the surface reflects.
fn light_corners_seen(tracer: &mut Tracer, hit: &SurfaceHit) -> u32 {
    let lights = &tracer.world.lights;
    if lights.effective_kind() != LightSamplerKind::All || hit.reflectance == Vec3::ZERO || hit.emitted != Vec3::ZERO {
        return 0;
    }
    let world = tracer.world;
    let quads = world.lights.lights.iter().filter(|l| l.parallelogram().is_some()).take(PENUMBRA_LIGHTS);
    let mut sees = 0;
    for (i, light) in quads.enumerate() {
        for (k, (a, b)) in [(0.01, 0.01), (0.99, 0.01), (0.01, 0.99), (0.99, 0.99)].into_iter().enumerate() {
            // The light's own sample at the unit square's corner is its rectangle's corner
            // (both maps take the square's boundary to the rectangle's); `None` behind it.
            let Some(l) = light.sample(hit.position, Vec2::new(a, b)) else { continue };
            if l.direction.dot(hit.geometric_normal) > 0.0
                && l.direction.dot(hit.normal) > 0.0
                && !tracer.occluded(hit.spawn(l.direction), l.direction, l.distance)
            {
                sees |= 1 << (4 * i + k);
            }
        }
    }
    sees
}

/// Whether a shadow's edge may cross a pixel with these corners: they do not all see the same
/// corners of each quad light, or one sees only some of a light's corners.
fn penumbra(c: [&Option<Corner>; 4]) -> bool {
    let mut sees = c.iter().filter_map(|c| c.map(|c| c.sees));
    let partial = |m: u32| (0..PENUMBRA_LIGHTS).any(|i| !matches!((m >> (4 * i)) & 15, 0 | 15));
    let Some(first) = sees.next() else { return false };
    partial(first) || sees.any(|m| m != first || partial(m))
}

/// Whether two corners lie on different sides of a geometric edge (module doc).
pub fn corners_differ(a: &Option<Corner>, b: &Option<Corner>) -> bool {
    match (a, b) {
        (None, None) => false,
        (Some(a), Some(b)) => {
            let tolerance = PLANE_PIXELS * a.footprint.min(b.footprint);
            let off_plane =
                (b.position - a.position).dot(a.normal).abs().max((a.position - b.position).dot(b.normal).abs());
            let albedo =
                (a.albedo - b.albedo).abs().max_element() > ALBEDO_TOLERANCE * a.albedo.max(b.albedo).max_element();
            a.surface_id != b.surface_id || a.normal.dot(b.normal) < CREASE_COS || off_plane > tolerance || albedo
        }
        _ => true,
    }
}

/// Whether two corners see different emission (an emitter's outline between them).
pub fn emission_differs(a: &Option<Corner>, b: &Option<Corner>) -> bool {
    let e = |c: &Option<Corner>| c.map_or(Vec3::ZERO, |c| c.emitted);
    e(a) != e(b)
}

/// Flags of one pixel from its four corners: (raw edge, outline, penumbra).
fn pixel_flags(c: [&Option<Corner>; 4]) -> (bool, bool, bool) {
    let pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    let edge = pairs.iter().any(|&(i, j)| corners_differ(c[i], c[j]));
    let outline = pairs.iter().any(|&(i, j)| emission_differs(c[i], c[j]));
    (edge, outline, penumbra(c))
}

/// Per-pixel edge and outline flags of a rectangle of the image ([`EdgeMask::new`]).
#[derive(Clone, Debug)]
pub struct EdgeMask {
    bounds: PixelBounds,
    /// Bit 0: edge pixel (takes the edge samples); bit 1: on an emitter's outline.
    flags: Vec<u8>,
    /// Camera samples an edge pixel takes at least (`edge-samples`; 0: none).
    edge_samples: u32,
    /// What making the mask cost (for the cache's busy-thread accounting).
    pub cost: MaskCost,
}

/// Wall time and busy thread time of [`EdgeMask::new`] (its corner rays, on the current pool).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MaskCost {
    pub wall_seconds: f64,
    pub busy_thread_seconds: f64,
}

/// Runs `f`, adding its duration in nanoseconds to `busy` (leaf work of a parallel loop).
fn busy_in<T>(busy: &std::sync::atomic::AtomicU64, f: impl FnOnce() -> T) -> T {
    let start = std::time::Instant::now();
    let out = f();
    busy.fetch_add(start.elapsed().as_nanos() as u64, std::sync::atomic::Ordering::Relaxed);
    out
}

const EDGE: u8 = 1;
const OUTLINE: u8 = 2;
const PENUMBRA: u8 = 4;

/// How many times its lights' `nsamples` a camera sample of a penumbra pixel takes.
pub const PENUMBRA_LIGHT_FACTOR: u32 = 4;

/// Camera samples of an edge pixel of a `spp` render asked for at least `edge_samples`: the
/// smallest multiple of `spp` that reaches it, at most 16 × `spp`; `spp` itself when
/// `edge_samples` ≤ `spp` (so renders of 64 spp and more are unchanged by the default).
pub fn edge_spp(spp: u32, edge_samples: u32) -> u32 {
    if edge_samples <= spp || spp == 0 {
        return spp;
    }
    spp * edge_samples.div_ceil(spp).min(16)
}

impl EdgeMask {
    /// No pixel flagged (supersampling off).
    pub fn none(bounds: PixelBounds) -> EdgeMask {
        EdgeMask { bounds, flags: Vec::new(), edge_samples: 0, cost: MaskCost::default() }
    }

    /// The flags of the pixels in `bounds` of a render whose edge pixels take at least
    /// `edge_samples` camera samples ([`EdgeMask::samples`]): traces the corners of `bounds`
    /// grown by two pixels (about one ray per pixel), in parallel on the current rayon pool.
    /// With `edge_samples` 0 only the outlines are flagged (still the same rays).
    pub fn new(world: &World, bounds: PixelBounds, edge_samples: u32) -> EdgeMask {
        let start = std::time::Instant::now();
        let busy = std::sync::atomic::AtomicU64::new(0);
        let (w, h) = (world.camera.width() as i64, world.camera.height() as i64);
        let r = REACH as i64;
        // Pixels px0..px1 × py0..py1 (bounds grown by REACH, clipped to the image) need corners
        // px0..=px1 × py0..=py1.
        let (px0, px1) = ((bounds.x0 as i64 - r).max(0), (bounds.x1 as i64 + r).min(w));
        let (py0, py1) = ((bounds.y0 as i64 - r).max(0), (bounds.y1 as i64 + r).min(h));
        // The corners row by row, each row made (memory included) by the thread that traces
        // it: one image-sized buffer filled first would be written by one thread alone.
        let corners: Vec<Vec<Option<Corner>>> = (py0..py1 + 1)
            .into_par_iter()
            .map(|cy| {
                busy_in(&busy, || {
                    let mut tracer = world.tracer();
                    (px0..=px1).map(|cx| corner_with(&mut tracer, Vec2::new(cx as f32, cy as f32))).collect()
                })
            })
            .collect();
        let at = |cx: i64, cy: i64| &corners[(cy - py0) as usize][(cx - px0) as usize];
        // The next loops write their rows in place (no per-row vectors collected and
        // concatenated).
        let raw = |x: i64, y: i64| pixel_flags([at(x, y), at(x + 1, y), at(x, y + 1), at(x + 1, y + 1)]);
        let pw = (px1 - px0) as usize;
        let mut grown: Vec<(bool, bool, bool)> = vec![(false, false, false); (py1 - py0) as usize * pw];
        grown.par_chunks_mut(pw.max(1)).enumerate().for_each(|(row, out)| {
            busy_in(&busy, || {
                let y = py0 + row as i64;
                for (slot, x) in out.iter_mut().zip(px0..px1) {
                    *slot = raw(x, y);
                }
            })
        });
        let grown_at = |x: i64, y: i64| grown[(y - py0) as usize * pw + (x - px0) as usize];
        // Through a lens an emitter's outline blurs: the pinhole positions of the outline
        // correction would track it no longer (still unbiased, but noisier), so none is made.
        let outlines = !world.camera.has_lens();
        let pixel_flag = |x: i64, y: i64| {
            let edge = grown_at(x, y).0;
            // An outline through a corner or a strip thinner than a pixel can leave a pixel
            // whose corners agree: the outline's neighbours are outline pixels too.
            let near = |d: i64| (y - d).max(py0)..(y + d + 1).min(py1);
            let outline =
                outlines && near(1).any(|ny| ((x - 1).max(px0)..(x + 2).min(px1)).any(|nx| grown_at(nx, ny).1));
            let mut f = if outline { OUTLINE } else { 0 };
            if grown_at(x, y).2 {
                f |= PENUMBRA;
            }
            if edge && edge_samples > 0 {
                let mut count = 0;
                for ny in near(r) {
                    for nx in (x - r).max(px0)..(x + r + 1).min(px1) {
                        count += grown_at(nx, ny).0 as u32;
                    }
                }
                if count <= DENSE_EDGES {
                    f |= EDGE;
                }
            }
            f
        };
        let (x0, x1) = (bounds.x0 as i64, bounds.x1 as i64);
        let bw = bounds.width() as usize;
        let mut flags: Vec<u8> = vec![0; bounds.height() as usize * bw];
        flags.par_chunks_mut(bw.max(1)).enumerate().for_each(|(row, out)| {
            busy_in(&busy, || {
                let y = bounds.y0 as i64 + row as i64;
                for (slot, x) in out.iter_mut().zip(x0..x1) {
                    *slot = pixel_flag(x, y);
                }
            })
        });
        let cost = MaskCost {
            wall_seconds: start.elapsed().as_secs_f64(),
            busy_thread_seconds: busy.into_inner() as f64 * 1e-9,
        };
        EdgeMask { bounds, flags, edge_samples, cost }
    }

    fn flag(&self, Pixel { x, y }: Pixel) -> u8 {
        if self.flags.is_empty() || !self.bounds.contains(x, y) {
            return 0;
        }
        let i = (y - self.bounds.y0) as usize * self.bounds.width() as usize + (x - self.bounds.x0) as usize;
        self.flags[i]
    }

    /// Whether `pixel` takes the edge samples.
    pub fn is_edge(&self, pixel: Pixel) -> bool {
        self.flag(pixel) & EDGE != 0
    }

    /// Whether an emitter's outline crosses `pixel` (its corners see different emission).
    pub fn on_outline(&self, pixel: Pixel) -> bool {
        self.flag(pixel) & OUTLINE != 0
    }

    /// How many times the lights' `nsamples` the camera samples of `pixel` take:
    /// [`PENUMBRA_LIGHT_FACTOR`] where a shadow's edge may cross it, else 1.
    pub fn light_factor(&self, pixel: Pixel) -> u32 {
        if self.flag(pixel) & PENUMBRA != 0 {
            PENUMBRA_LIGHT_FACTOR
        } else {
            1
        }
    }

    /// Camera samples `pixel` of a `spp` render takes: [`edge_spp`] on an edge pixel.
    pub fn samples(&self, pixel: Pixel, spp: u32) -> u32 {
        if self.is_edge(pixel) {
            edge_spp(spp, self.edge_samples)
        } else {
            spp
        }
    }

    /// Edge pixels among the mask's.
    pub fn edge_count(&self) -> usize {
        self.flags.iter().filter(|&&f| f & EDGE != 0).count()
    }
}

/// Outline positions a pixel takes in all ([`outline_positions`]): 64 per sample at 4 spp.
/// Each is one camera ray and no shading: the pixel's emission, which can be hundreds of times
/// what surrounds it (a luminaire against its ceiling), converges from them alone.
pub const OUTLINE_PIXEL_POSITIONS: u32 = 256;

/// Outline positions per camera sample of a `spp` render: [`OUTLINE_PIXEL_POSITIONS`] over the
/// pixel's samples, at least one.
pub fn outline_positions(spp: u32) -> u32 {
    OUTLINE_PIXEL_POSITIONS.div_ceil(spp.max(1)).max(1)
}

/// Stream domain of the outline positions (the pixel index is xor-ed in).
const OUTLINE_DOMAIN: u64 = 0x6f75_746c_0000_0000;

/// Values of several sub-pixel positions, summed apart by the sign of the pixel filter where
/// they lie, and how many lie on each side ([`AdaptiveSampling::edge_direct_lighting`]; all
/// are positive under a positive filter). [`PixelFilter::pixel_mean`] makes their mean.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SignedSums {
    pub plus: Vec3,
    pub minus: Vec3,
    pub positive: u32,
    pub negative: u32,
}

impl SignedSums {
    /// Adds `value`, of filter weight `weight` (±1).
    pub fn add(&mut self, weight: f32, value: Vec3) {
        *self.side(weight) += value;
    }

    /// Counts one more position of filter weight `weight` (±1) and returns its side's sum, for
    /// a value added in parts.
    pub fn side(&mut self, weight: f32) -> &mut Vec3 {
        if weight < 0.0 {
            self.negative += 1;
            &mut self.minus
        } else {
            self.positive += 1;
            &mut self.plus
        }
    }

    /// Their mean under `filter`.
    pub fn mean(&self, filter: &PixelFilter) -> Vec3 {
        filter.pixel_mean(self.positive, self.negative).of(self.plus, self.minus)
    }
}

/// A camera sample of a pixel an emitter's outline crosses, and how many sub-pixel positions
/// re-estimate the emission it sees ([`outline_correction`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutlineSample {
    pub pixel: Pixel,
    /// The camera sample's index among the pixel's.
    pub index: u32,
    /// Its raster position.
    pub raster: Vec2,
    /// Sub-pixel positions its emission is estimated from.
    pub positions: u32,
}

/// What to add to camera sample `sample.index` (raster position `sample.raster`) of
/// `sample.pixel`, a pixel an emitter's outline crosses, so that the emission it sees directly
/// is estimated from `sample.positions` sub-pixel positions instead of its own one: the mean
/// emission seen at those positions minus the emission seen at its own
/// (docs/light-sampling.md §"Emitter outlines"). Both are drawn from the pixel filter (under
/// a filter with negative lobes the positions' mean is the pixel's own kind,
/// [`PixelFilter::pixel_mean`], and each camera sample's share of the pixel sums to 1), so the
/// correction has mean zero and the pixel stays unbiased; the positions are [`Stream::set2`]
/// of a stream of the pixel's own, so a pixel's samples together draw one stratified set. A
/// pure function of its arguments.
pub fn outline_correction(tracer: &mut Tracer, sampler: Sampler, sample: OutlineSample) -> Vec3 {
    let OutlineSample { pixel, index, raster, positions } = sample;
    let world = tracer.world;
    let domain = pixel.y as u64 * world.camera.width() as u64 + pixel.x as u64;
    let set = sampler.stream(OUTLINE_DOMAIN ^ domain, index as u64).set2(positions);
    let (base, filter) = (pixel.corner(), &world.pixel_filter);
    // Eight positions a packet, summed in their order.
    let mut sums = SignedSums::default();
    let mut rays = [world.camera.ray(base); 8];
    let mut weights = [1.0f32; 8];
    for first in (0..set.len()).step_by(8) {
        let n = (set.len() - first).min(8);
        for (k, (ray, w)) in rays.iter_mut().zip(&mut weights).take(n as usize).enumerate() {
            let offset = filter.offset(set.point(first + k as u32));
            *ray = world.camera.ray(base + offset);
            *w = filter.weight_at(offset);
        }
        let seen = tracer.seen_emission8(&rays[..n as usize]);
        // Each position is a camera ray of its own: the film clamps what it sees.
        let clamp = &world.sample_clamp;
        seen.iter().zip(&weights).take(n as usize).for_each(|(e, w)| sums.add(*w, clamp.apply(*e)));
    }
    let own = world.camera.ray(raster);
    sums.mean(filter) - tracer.seen_emission(&own)
}

/// Sub-pixel positions per camera sample at which a pixel on the outline of a light
/// re-estimates the emission it sees ([`outline_emission_correction`]): at 4 spp, 64 a pixel.
pub const OUTLINE_EMISSION_SAMPLES: u32 = 16;

/// Whether the image of an emitter's outline crosses `pixel`: the camera rays through the
/// pixel's four corners do not all see the same emission (renders compute it once per image
/// for every pixel: [`EdgeMask`]). Four rays.
pub fn on_emitter_outline(world: &World, pixel: Pixel) -> bool {
    let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
        .map(|(dx, dy)| corner(world, pixel.corner() + Vec2::new(dx, dy)));
    corners[1..].iter().any(|c| emission_differs(&corners[0], c))
}

/// [`outline_correction`] with [`OUTLINE_EMISSION_SAMPLES`] positions on pixels
/// [`on_emitter_outline`], zero elsewhere (tests and studies; renders test a per-image mask).
pub fn outline_emission_correction(tracer: &mut Tracer, sampler: Sampler, sample: PixelSample, raster: Vec2) -> Vec3 {
    if !on_emitter_outline(tracer.world, sample.pixel) {
        return Vec3::ZERO;
    }
    let outline =
        OutlineSample { pixel: sample.pixel, index: sample.index, raster, positions: OUTLINE_EMISSION_SAMPLES };
    outline_correction(tracer, sampler, outline)
}

/// Which of the component's per-pixel refinements a driver takes. Both take the edge samples
/// and the outline correction ([`PixelPlan::samples`], [`PixelPlan::outline`]), so a pixel's
/// sample counts are the same under either; the others differ by driver, each for its reason
/// ([`Refinements::PIXEL_DRIVER`], [`Refinements::CACHE`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Refinements {
    /// The pixel's camera hits share kept light importances ([`crate::light::pixel`]): its
    /// samples must run in order on one thread, one pixel after another.
    pub kept_importances: bool,
    /// Next-event estimation is told that an edge pixel is supersampled
    /// ([`PixelState::supersampled`]: one light a camera hit instead of two).
    pub supersampled_light_choice: bool,
    /// A penumbra pixel's camera hits take [`PENUMBRA_LIGHT_FACTOR`] × the lights' samples
    /// (not on edge pixels, whose many positions already take many).
    pub penumbra_light_samples: bool,
}

impl Refinements {
    /// The per-pixel driver's: a pixel's samples run in order on one thread, so they keep the
    /// pixel's light importances and say whether it is supersampled. Its integrators estimate
    /// each camera sample whole and take no penumbra factor: their recorded images (the
    /// goldens, the digests) were made without it, and it would change them.
    pub const PIXEL_DRIVER: Refinements =
        Refinements { kept_importances: true, supersampled_light_choice: true, penumbra_light_samples: false };

    /// The irradiance cache's camera samples: each is a pure function of (pixel, sample), since
    /// the reshade pass and the farm's replay trace single samples again out of their pixel's
    /// order, so nothing is kept from one sample to the next, and its camera hits choose lights
    /// as a pixel that is not supersampled does (its edge pixel's direct part already averages
    /// the extra positions of [`AdaptiveSampling::edge_direct_lighting`]; its images and cache
    /// files were made so). Its penumbra pixels take the light factor.
    pub const CACHE: Refinements =
        Refinements { kept_importances: false, supersampled_light_choice: false, penumbra_light_samples: true };
}

/// What the component decided for one pixel of a `spp` render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelPlan {
    /// Camera samples the pixel takes ([`EdgeMask::samples`]): `spp`, or a multiple of it on
    /// an edge pixel.
    pub samples: u32,
    /// Sub-pixel positions per camera sample of the outline correction ([`outline_positions`]
    /// on an outline pixel; ≤ 1: none).
    pub outline: u32,
    /// Times the lights' `nsamples` each camera hit takes ([`EdgeMask::light_factor`] where
    /// the driver takes it and the pixel is not supersampled, else 1).
    pub light_factor: u32,
    /// Whether the pixel takes more samples than `spp`.
    pub supersampled: bool,
}

irrgrad_math::declare_settings! {
    /// What the component adds to a render: camera samples for the pixels a silhouette, crease
    /// or material boundary crosses.
    pub struct AdaptiveSettings {
        /// Camera samples a pixel that a silhouette, crease or material boundary crosses takes
        /// at least (a multiple of the spp, at most 16×; [`EdgeMask`] finds them); 0 or ≤ spp:
        /// none are added.
        edge_samples: u32 = Spec {
            name: "edge-samples", scene_keys: &[], kind: Kind::Count { min: 0, max: 65536 },
            default: "64", value_name: "N",
            help: "Camera samples an edge pixel (silhouette, crease, found from its corner rays) takes at least; 0 = off",
            binds_cache: false,
        },
    }
}

impl Copy for AdaptiveSettings {}

/// The component for one render: the mask of the pixels it renders, the sampler of the outline
/// positions and the driver's refinements.
#[derive(Clone, Debug)]
pub struct AdaptiveSampling {
    pub mask: EdgeMask,
    pub sampler: Sampler,
    pub refinements: Refinements,
}

impl AdaptiveSampling {
    /// The component for the pixels in `bounds` of a render drawing with `sampler`, whose edge
    /// pixels take at least `settings.edge_samples` camera samples (the `edge-samples` setting);
    /// builds the mask ([`EdgeMask::new`]) on the current rayon pool.
    pub fn new(
        world: &World,
        bounds: PixelBounds,
        sampler: Sampler,
        settings: AdaptiveSettings,
        refinements: Refinements,
    ) -> AdaptiveSampling {
        AdaptiveSampling { mask: EdgeMask::new(world, bounds, settings.edge_samples), sampler, refinements }
    }

    /// The plan of `pixel` in a `spp` render.
    pub fn plan(&self, pixel: Pixel, spp: u32) -> PixelPlan {
        let samples = self.mask.samples(pixel, spp);
        let supersampled = samples > spp;
        let outline = if self.mask.on_outline(pixel) { outline_positions(samples) } else { 0 };
        let light_factor =
            if self.refinements.penumbra_light_samples && !supersampled { self.mask.light_factor(pixel) } else { 1 };
        PixelPlan { samples, outline, light_factor, supersampled }
    }

    /// Opens the pixel of `plan` on `state`: its light importances are kept and its
    /// supersampling told where the driver's refinements say so.
    pub fn begin_pixel(&self, state: &mut PixelState, plan: &PixelPlan) {
        if self.refinements.kept_importances {
            state.begin_pixel(self.refinements.supersampled_light_choice && plan.supersampled);
        } else {
            state.supersampled = self.refinements.supersampled_light_choice && plan.supersampled;
        }
    }

    /// The outline correction of camera sample `sample` (at `raster`) under `plan`, zero where
    /// the pixel takes none.
    pub fn outline_term(&self, tracer: &mut Tracer, plan: &PixelPlan, sample: PixelSample, raster: Vec2) -> Vec3 {
        if plan.outline <= 1 {
            return Vec3::ZERO;
        }
        let outline = OutlineSample { pixel: sample.pixel, index: sample.index, raster, positions: plan.outline };
        outline_correction(tracer, self.sampler, outline)
    }

    /// The direct part (emission and direct light at the end of the specular chain, as the
    /// cache's camera samples compute it) summed over camera sample `sample`'s share of an edge
    /// pixel's extra positions: a `spp` render (`sample.spp`) whose pixel takes `n` =
    /// `plan.samples` (a multiple of `spp`) gives sample `s` the samples spp + s·(n/spp − 1) +
    /// j, j < n/spp − 1, of the pixel's `n` ([`camera_sample_of`], drawn as for `n`; under
    /// Sobol its first `spp` are the own samples, so all `n` are one stratified set). Each is
    /// drawn from the pixel filter, so the (filter-weighted) mean of the own sample's direct
    /// part and these is an unbiased estimate of the pixel's (`docs/light-sampling.md`,
    /// "Edges"). On an outline pixel each adds its [`outline_correction`] from `plan.outline`
    /// positions (> 1). Returns the positions' values summed by the sign of the filter where
    /// they lie (all positive under a positive filter).
    pub fn edge_direct_lighting(
        &self,
        tracer: &mut Tracer,
        state: &mut PixelState,
        sample: PixelSample,
        plan: &PixelPlan,
        depth: ChainDepth,
    ) -> SignedSums {
        let PixelSample { pixel, index: s, spp } = sample;
        let n = plan.samples;
        let ChainDepth { max_specular, bounces } = depth;
        let world = tracer.world;
        let extra = n / spp.max(1) - 1;
        let filter = &world.pixel_filter;
        let mut sums = SignedSums::default();
        for j in 0..extra {
            let own = PixelSample { pixel, index: spp + s * extra + j, spp: n };
            let (raster, mut stream) = camera_sample_of(world, self.sampler, false, own);
            let ray = camera_ray(world, raster, &stream);
            let chain = follow_chain(tracer, state, &ray, max_specular, bounces, &mut stream);
            let outline = self.outline_term(tracer, plan, own, raster);
            let direct = match &chain.hit {
                Some(hit) => {
                    chain.weight * camera_direct_lighting_times(tracer, state, hit, &mut stream, plan.light_factor)
                }
                None => Vec3::ZERO,
            };
            let into = sums.side(filter.weight_at(raster - pixel.corner()));
            if world.sample_clamp.is_off() {
                // Each part goes straight into its side's sum (the order the sums have always had).
                *into += chain.radiance;
                *into += outline;
                *into += direct;
            } else {
                // Each position is a camera ray of its own: the film clamps its direct part.
                *into += world.sample_clamp.apply(chain.radiance + outline + direct);
            }
        }
        sums
    }
}

/// Camera samples of a pixel driver's thread: the state passed to next-event estimation and
/// the plan of the pixel being estimated.
#[derive(Debug, Default)]
pub struct DriverState {
    pub pixel: PixelState,
    pub plan: Option<PixelPlan>,
}

/// The per-pixel driver's estimator ([`crate::exec::PixelEstimator`]): each camera sample is
/// `li` (radiance into `values`, with the pixel's state), plus the outline correction on the
/// image's value.
pub struct PixelDriver<F> {
    pub sampling: AdaptiveSampling,
    pub li: F,
}

impl<F> PixelEstimator for PixelDriver<F>
where
    F: Fn(&mut Tracer, &mut PixelState, Vec2, &mut Stream, &mut [Vec3]) + Sync,
{
    type State = DriverState;

    fn thread_state(&self) -> DriverState {
        DriverState::default()
    }

    fn begin_pixel(&self, state: &mut DriverState, pixel: Pixel, spp: u32) -> u32 {
        let plan = self.sampling.plan(pixel, spp);
        self.sampling.begin_pixel(&mut state.pixel, &plan);
        state.plan = Some(plan);
        plan.samples
    }

    fn sample(
        &self,
        tracer: &mut Tracer,
        state: &mut DriverState,
        sample: PixelSample,
        raster: Vec2,
        stream: &mut Stream,
        values: &mut [Vec3],
    ) {
        (self.li)(tracer, &mut state.pixel, raster, stream, values);
        if let Some(plan) = &state.plan {
            values[0] += self.sampling.outline_term(tracer, plan, sample, raster);
        }
    }

    fn end_pixel(&self, state: &mut DriverState) {
        state.pixel.end_pixel();
        state.plan = None;
    }
}

/// [`crate::exec::render_pixels`] with the per-pixel driver's adaptive sampling: edge pixels
/// ([`EdgeMask`]) take [`edge_spp`] samples instead of `spp`, pixels an emitter's outline
/// crosses add the mean-zero [`outline_correction`] to the image's value of each sample, and
/// `li` is passed the pixel's state ([`Refinements::PIXEL_DRIVER`]).
pub fn render_pixels<F>(
    world: &World,
    job: PixelJob,
    settings: AdaptiveSettings,
    li: F,
) -> Result<PixelRun, ThreadError>
where
    F: Fn(&mut Tracer, &mut PixelState, Vec2, &mut Stream, &mut [Vec3]) + Sync + Send,
{
    exec::render_pixels(world, job, || PixelDriver {
        sampling: AdaptiveSampling::new(world, job.bounds, job.sampler, settings, Refinements::PIXEL_DRIVER),
        li,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 × 4 mask: an edge pixel, an outline pixel, an edge pixel on an outline, a penumbra
    /// pixel and a penumbra edge pixel.
    fn mask() -> EdgeMask {
        let mut flags = vec![0u8; 16];
        flags[1] = EDGE;
        flags[2] = OUTLINE;
        flags[5] = EDGE | OUTLINE;
        flags[6] = PENUMBRA;
        flags[9] = EDGE | PENUMBRA;
        EdgeMask { bounds: PixelBounds::full(4, 4), flags, edge_samples: 64, cost: MaskCost::default() }
    }

    #[test]
    fn both_drivers_give_a_pixel_the_same_sample_counts() {
        let sampling = |refinements| AdaptiveSampling { mask: mask(), sampler: Sampler::default(), refinements };
        let (driver, cache) = (sampling(Refinements::PIXEL_DRIVER), sampling(Refinements::CACHE));
        let estimator = PixelDriver {
            sampling: driver.clone(),
            li: |_: &mut Tracer, _: &mut PixelState, _, _: &mut Stream, _: &mut [Vec3]| {},
        };
        for spp in [1, 4, 16, 64, 128] {
            for i in 0..16 {
                let pixel = Pixel::of_index(i, 4);
                let (a, b) = (driver.plan(pixel, spp), cache.plan(pixel, spp));
                assert_eq!((a.samples, a.outline, a.supersampled), (b.samples, b.outline, b.supersampled), "{pixel:?}");
                let mut state = DriverState::default();
                assert_eq!(estimator.begin_pixel(&mut state, pixel, spp), a.samples);
                assert_eq!(state.pixel.supersampled, a.supersampled);
                estimator.end_pixel(&mut state);
                assert!(!state.pixel.supersampled);
                // Only the cache takes the penumbra factor, and not on an edge pixel it supersamples.
                assert_eq!(a.light_factor, 1);
                let penumbra = i == 6 || (i == 9 && !b.supersampled);
                assert_eq!(b.light_factor, if penumbra { PENUMBRA_LIGHT_FACTOR } else { 1 }, "{pixel:?}");
                // The cache's samples are never told they are supersampled.
                let mut cache_state = PixelState::outside_pixel();
                cache.begin_pixel(&mut cache_state, &b);
                assert!(!cache_state.supersampled);
            }
        }
        let edge = Pixel { x: 1, y: 0 };
        assert_eq!(driver.plan(edge, 4).samples, 64);
        assert_eq!(driver.plan(edge, 64).samples, 64);
        assert_eq!(driver.plan(Pixel { x: 2, y: 0 }, 4).outline, outline_positions(4));
        assert_eq!(driver.plan(Pixel { x: 1, y: 1 }, 4).outline, outline_positions(64));
    }
}
