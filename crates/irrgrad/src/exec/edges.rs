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
use crate::embree::Coherence;
use crate::light::LightSamplerKind;
use crate::tile::PixelBounds;
use crate::world::{SurfaceHit, Tracer, World};
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::Sampler;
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

fn corner_with(tracer: &mut crate::world::Tracer, raster: Vec2) -> Option<Corner> {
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
fn light_corners_seen(tracer: &mut crate::world::Tracer, hit: &SurfaceHit) -> u32 {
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
        EdgeMask { bounds, flags: Vec::new(), edge_samples: 0 }
    }

    /// The flags of the pixels in `bounds` of a render whose edge pixels take at least
    /// `edge_samples` camera samples ([`EdgeMask::samples`]): traces the corners of `bounds`
    /// grown by two pixels (about one ray per pixel), in parallel on the current rayon pool.
    /// With `edge_samples` 0 only the outlines are flagged (still the same rays).
    pub fn new(world: &World, bounds: PixelBounds, edge_samples: u32) -> EdgeMask {
        let (w, h) = (world.camera.width() as i64, world.camera.height() as i64);
        let r = REACH as i64;
        // Pixels px0..px1 × py0..py1 (bounds grown by REACH, clipped to the image) need corners
        // px0..=px1 × py0..=py1.
        let (px0, px1) = ((bounds.x0 as i64 - r).max(0), (bounds.x1 as i64 + r).min(w));
        let (py0, py1) = ((bounds.y0 as i64 - r).max(0), (bounds.y1 as i64 + r).min(h));
        let cw = (px1 - px0 + 1) as usize;
        let corners: Vec<Option<Corner>> = (py0..=py1)
            .into_par_iter()
            .flat_map_iter(|cy| {
                let mut tracer = world.tracer();
                (px0..=px1).map(|cx| corner_with(&mut tracer, Vec2::new(cx as f32, cy as f32))).collect::<Vec<_>>()
            })
            .collect();
        let at = |cx: i64, cy: i64| &corners[(cy - py0) as usize * cw + (cx - px0) as usize];
        let raw = |x: i64, y: i64| pixel_flags([at(x, y), at(x + 1, y), at(x, y + 1), at(x + 1, y + 1)]);
        let pw = (px1 - px0) as usize;
        let grown: Vec<(bool, bool, bool)> =
            (py0..py1).into_par_iter().flat_map_iter(|y| (px0..px1).map(move |x| raw(x, y))).collect();
        let grown_at = |x: i64, y: i64| grown[(y - py0) as usize * pw + (x - px0) as usize];
        let pixel_flag = |x: i64, y: i64| {
            let edge = grown_at(x, y).0;
            // An outline through a corner or a strip thinner than a pixel can leave a pixel
            // whose corners agree: the outline's neighbours are outline pixels too.
            let near = |d: i64| (y - d).max(py0)..(y + d + 1).min(py1);
            let outline = near(1).any(|ny| ((x - 1).max(px0)..(x + 2).min(px1)).any(|nx| grown_at(nx, ny).1));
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
        let flags: Vec<u8> = (bounds.y0 as i64..bounds.y1 as i64)
            .into_par_iter()
            .flat_map_iter(|y| (x0..x1).map(move |x| pixel_flag(x, y)))
            .collect();
        EdgeMask { bounds, flags, edge_samples }
    }

    fn flag(&self, x: u32, y: u32) -> u8 {
        if self.flags.is_empty() || !self.bounds.contains(x, y) {
            return 0;
        }
        let i = (y - self.bounds.y0) as usize * self.bounds.width() as usize + (x - self.bounds.x0) as usize;
        self.flags[i]
    }

    /// Whether pixel (x, y) takes the edge samples.
    pub fn is_edge(&self, x: u32, y: u32) -> bool {
        self.flag(x, y) & EDGE != 0
    }

    /// Whether an emitter's outline crosses pixel (x, y) (its corners see different emission).
    pub fn on_outline(&self, x: u32, y: u32) -> bool {
        self.flag(x, y) & OUTLINE != 0
    }

    /// How many times the lights' `nsamples` the camera samples of pixel (x, y) take:
    /// [`PENUMBRA_LIGHT_FACTOR`] where a shadow's edge may cross it, else 1.
    pub fn light_factor(&self, x: u32, y: u32) -> u32 {
        if self.flag(x, y) & PENUMBRA != 0 {
            PENUMBRA_LIGHT_FACTOR
        } else {
            1
        }
    }

    /// Camera samples pixel (x, y) of a `spp` render takes: [`edge_spp`] on an edge pixel.
    pub fn samples(&self, x: u32, y: u32, spp: u32) -> u32 {
        if self.is_edge(x, y) {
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

/// What to add to camera sample `sample` (raster position `raster`) of pixel (x, y), a pixel an
/// emitter's outline crosses, so that the emission it sees directly is estimated from
/// `positions` sub-pixel positions instead of its own one: the mean emission seen at those
/// positions minus the emission seen at `raster` (docs/light-sampling.md §"Emitter outlines").
/// Both are uniform over the pixel (the box filter), so the correction has mean zero and the
/// pixel stays unbiased; the positions are [`irrgrad_math::sampler::Stream::set2`] of a stream of the pixel's own, so
/// a pixel's samples together draw one stratified set. A pure function of its arguments.
pub fn outline_correction(
    tracer: &mut Tracer,
    sampler: Sampler,
    (x, y): (u32, u32),
    sample: u32,
    positions: u32,
    raster: Vec2,
) -> Vec3 {
    let world = tracer.world;
    let pixel = y as u64 * world.camera.width() as u64 + x as u64;
    let set = sampler.stream(OUTLINE_DOMAIN ^ pixel, sample as u64).set2(positions);
    let base = Vec2::new(x as f32, y as f32);
    let mut sum = Vec3::ZERO;
    for j in 0..set.len() {
        let ray = world.camera.ray(base + set.point(j));
        sum += tracer.seen_emission(&ray);
    }
    let own = world.camera.ray(raster);
    sum / set.len() as f32 - tracer.seen_emission(&own)
}
