//! What a render will need in memory, estimated before anything is allocated, so a request
//! the machine cannot hold is refused with a number instead of ending in an allocation abort.
use crate::scene::{Geometry, LightDesc, SceneDescription, Shape};

/// Bytes per pixel of the film and its accumulation buffers, with AOVs (RGB image, five AOV
/// layers, the per-pixel sums of the cache integrator and the row buffers of the pixel driver).
const FILM_BYTES_PER_PIXEL: u64 = 12 * 6 + 4 * 2 + 64 + 12 * 3;
/// Bytes per record (the record, its octree entry and lookup data); the estimate assumes up
/// to one record per pixel, the worst case of a minimum spacing of one pixel.
const RECORD_BYTES: u64 = 144 + 16 + 32;
/// Bytes per triangle as loaded and as Embree holds it (positions, indices, normals, BVH).
const TRIANGLE_BYTES: u64 = 36 + 12 + 36 + 64;
/// Bytes per triangle of the fast twin's BVH ([`crate::embree::Device::watertight`]), for each
/// Embree scene small enough to get one.
const TWIN_BVH_BYTES: u64 = 64;
/// Bytes per texel of a texture image (linear RGB f32); an environment map also holds a
/// sampling density of about as much again.
const TEXEL_BYTES: u64 = 12;
/// Camera samples the cache integrator holds at once per chunk.
const CHUNK_SAMPLE_BYTES: u64 = (1 << 20) * 96;

/// Estimated peak memory of a render, by part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryEstimate {
    pub film: u64,
    pub cache: u64,
    /// Meshes (with their uvs) and texture and environment images.
    pub geometry: u64,
}

impl MemoryEstimate {
    /// The estimate for `desc` rendered at `width` × `height`; `cache` adds the records and
    /// the chunk of camera samples of the irradiance cache.
    pub fn of(desc: &SceneDescription, width: u32, height: u32, cache: bool) -> MemoryEstimate {
        let pixels = width as u64 * height as u64;
        let triangles = |shapes: &[Shape]| -> u64 {
            shapes
                .iter()
                .map(|s| match &s.geometry {
                    Geometry::Triangles(m) => {
                        m.indices.len() as u64 * TRIANGLE_BYTES + m.uvs.as_ref().map_or(0, |t| t.len() as u64 * 8)
                    }
                    Geometry::Sphere { .. } => 64,
                })
                .sum()
        };
        let geometry = triangles(&desc.shapes) + desc.objects.iter().map(|o| triangles(&o.shapes)).sum::<u64>();
        // The fast twins of the world's own scene and of each object's (the default device's).
        let twin = |shapes: &[Shape]| -> u64 {
            let count = Shape::triangles_in(shapes);
            if count <= crate::embree::FAST_TWIN_MAX_TRIANGLES {
                count as u64 * TWIN_BVH_BYTES
            } else {
                0
            }
        };
        let geometry = geometry + twin(&desc.shapes) + desc.objects.iter().map(|o| twin(&o.shapes)).sum::<u64>();
        // Texture images (each read once) and environment maps with their sampling densities.
        let mut images = Vec::new();
        desc.materials.iter().for_each(|m| m.reflectance.images(&mut images));
        images.sort_by_key(|i| std::sync::Arc::as_ptr(i));
        images.dedup_by_key(|i| std::sync::Arc::as_ptr(*i));
        let texel_bytes = |i: &crate::texture::Image| i.width as u64 * i.height as u64 * TEXEL_BYTES;
        let textures = images.iter().map(|i| texel_bytes(i)).sum::<u64>()
            + desc
                .lights
                .iter()
                .map(|l| match l {
                    LightDesc::InfiniteMap { image, .. } => 2 * texel_bytes(image),
                    _ => 0,
                })
                .sum::<u64>();
        let geometry = geometry + textures;
        MemoryEstimate {
            film: pixels.saturating_mul(FILM_BYTES_PER_PIXEL),
            cache: if cache { pixels.saturating_mul(RECORD_BYTES).saturating_add(CHUNK_SAMPLE_BYTES) } else { 0 },
            geometry: geometry + desc.instances.len() as u64 * 128,
        }
    }

    pub fn total(&self) -> u64 {
        self.film.saturating_add(self.cache).saturating_add(self.geometry)
    }
}

/// Memory the system can give this process now (`MemAvailable` of /proc/meminfo), if known.
pub fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Bytes as a short human-readable figure ("1.4 GiB").
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_grows_with_pixels_and_the_cache() {
        let desc = SceneDescription::default();
        let small = MemoryEstimate::of(&desc, 64, 64, false);
        let big = MemoryEstimate::of(&desc, 100_000, 100_000, true);
        assert_eq!(small.cache, 0);
        assert!(big.total() > 1 << 40, "{}", human(big.total()));
        assert_eq!(human(3 << 29), "1.5 GiB");
    }
}
