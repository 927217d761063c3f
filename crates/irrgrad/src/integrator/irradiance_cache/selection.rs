//! Pixel selection for the psr order (Akimoto, Mase & Suenaga 1991, "Pixel-selected ray
//! tracing"): which pixels of a level are interpolated from their coarser neighbours.
use super::samples::PixelSum;
use crate::cache::order::{selection_neighbours, PSR_STRIDE};
use crate::embree::Coherence;
use crate::exec::{camera_sample, Pixel, PixelSample};
use crate::world::World;
use irrgrad_math::metrics::luminance;
use irrgrad_math::sampler::Sampler;
use rayon::prelude::*;

/// What surface a pixel's samples hit, for pixel selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum PixelSurface {
    /// Not shaded yet.
    Pending,
    /// Every sample missed the scene.
    Miss,
    /// Every sample hit this surface ([`crate::world::SurfaceHit::surface_id`]).
    Surface(u64),
    /// The samples hit different surfaces (an edge pixel): never interpolated from.
    Mixed,
}

impl PixelSurface {
    pub(super) fn of_hit(hit: &Option<crate::world::SurfaceHit>) -> PixelSurface {
        hit.map_or(PixelSurface::Miss, |h| PixelSurface::Surface(h.surface_id))
    }
    /// The surface of a pixel after adding one more sample's.
    pub(super) fn with(self, sample: PixelSurface) -> PixelSurface {
        match self {
            PixelSurface::Pending => sample,
            s if s == sample => s,
            _ => PixelSurface::Mixed,
        }
    }
}

/// What pixel selection reads: the earlier passes' surfaces and sums, and the tolerance on
/// the neighbours' luminances.
#[derive(Clone, Copy)]
pub(super) struct SelectionInput<'s> {
    pub world: &'s World,
    pub sampler: Sampler,
    pub spp: u32,
    pub surfaces: &'s [PixelSurface],
    pub sums: &'s [PixelSum],
    pub tolerance: f32,
}

/// Pixel selection (Akimoto, Mase & Suenaga 1991, "Pixel-selected ray tracing"): splits the
/// pixels of a psr level into those interpolated from their already-shaded neighbours and
/// those to shade, in parallel ([`select_pixel`] for each). Returns (interpolated pixel with
/// its neighbours, pixels to shade) and the primary rays traced.
#[allow(clippy::type_complexity)]
pub(super) fn select_pixels(input: SelectionInput, pixels: &[u32]) -> (Vec<(u32, Vec<u32>)>, Vec<u32>, u64) {
    let decided: Vec<(u32, Option<Vec<u32>>, u64)> = pixels
        .par_iter()
        .map(|&p| {
            let (ns, rays) = select_pixel(input, p);
            (p, ns, rays)
        })
        .collect();
    let rays = decided.iter().map(|d| d.2).sum();
    let (mut selected, mut shade) = (Vec::new(), Vec::new());
    for (p, ns, _) in decided {
        match ns {
            Some(ns) => selected.push((p, ns)),
            None => shade.push(p),
        }
    }
    (selected, shade, rays)
}

/// Whether pixel `p` is interpolated: when its four neighbours ([`selection_neighbours`]) are
/// all inside the image and hit one surface (or all missed), their luminances lie within the
/// tolerance of their mean, and its own first primary ray hits that surface too — the check
/// that keeps thin objects between lattice points from being interpolated away. Returns the
/// neighbours to interpolate from (`None`: shade it) and the primary rays traced.
pub(super) fn select_pixel(input: SelectionInput, p: u32) -> (Option<Vec<u32>>, u64) {
    let SelectionInput { world, sampler, spp, surfaces, sums, tolerance } = input;
    let w = world.camera.width();
    let h = world.camera.height();
    let ns: Vec<u32> =
        selection_neighbours(p % w, p / w, w, h, PSR_STRIDE).into_iter().map(|(x, y)| y * w + x).collect();
    let surface = ns.first().map(|&n| surfaces[n as usize]);
    // All four neighbours, inside the image: a pixel in the band past the last lattice
    // row or column has neighbours on one side only, and "interpolating" from them
    // extrapolates across whatever lies between them and the border.
    let agree = ns.len() == 4
        && matches!(surface, Some(PixelSurface::Miss | PixelSurface::Surface(_)))
        && ns.iter().all(|&n| Some(surfaces[n as usize]) == surface);
    if !agree {
        return (None, 0);
    }
    let lum: Vec<f32> = ns.iter().map(|&n| luminance(sums[n as usize].color)).collect();
    let mean = lum.iter().sum::<f32>() / lum.len() as f32;
    if lum.iter().any(|l| (l - mean).abs() > tolerance * mean.max(1e-4)) {
        return (None, 0);
    }
    let (raster, _) = camera_sample(world, sampler, PixelSample { pixel: Pixel::of_index(p, w), index: 0, spp });
    let mut tracer = world.tracer();
    let own = PixelSurface::of_hit(&tracer.intersect(&world.camera.ray(raster), Coherence::Coherent));
    ((Some(own) == surface).then_some(ns), tracer.rays)
}

/// A pixel's sums as the mean of its neighbours' (pixel selection).
pub(super) fn interpolate_pixel(sums: &[PixelSum], neighbours: &[u32]) -> PixelSum {
    let k = 1.0 / neighbours.len() as f32;
    let mut out = PixelSum::default();
    let mut sided = (0.0, 0u32);
    for &n in neighbours {
        let s = &sums[n as usize];
        out.color += s.color * k;
        out.direct += s.direct * k;
        out.indirect += s.indirect * k;
        out.irradiance += s.irradiance * k;
        out.records += s.records * k;
        if s.one_sided_samples > 0 {
            sided = (sided.0 + s.one_sided / s.one_sided_samples as f32, sided.1 + 1);
        }
    }
    if sided.1 > 0 {
        (out.one_sided, out.one_sided_samples) = (sided.0 / sided.1 as f32, 1);
    }
    out
}
