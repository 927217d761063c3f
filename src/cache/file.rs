//! Cache files: every record, bit-exact, bound to the scene and to the settings that change
//! records.
//!
//! Layout (little-endian):
//! ```text
//! magic "IRRGRADC" | version u32 | reserved u32 | scene fingerprint u64 | settings fingerprint u64
//! | record count u64 | count × 128-byte records | FNV-1a-64 checksum of all preceding bytes
//! ```
//! A record is id u32, position, normal, irradiance (3 f32 each), rotational and translational
//! gradients (9 f32 each), radius, raw radius, min radius, max radius (f32).
//!
//! The *scene fingerprint* is a hash of what the world looks like to the cache: the world's
//! bounds, geometry count, lights and environment, plus the caller's optional
//! [`scene_fingerprint`] of the `SceneDescription` (shape and triangle counts, per-shape bounds,
//! materials, emission, lights, instances). The *settings fingerprint* covers everything that
//! changes records: hemisphere, strata, bounces, radius mode, error threshold, radius and pixel
//! clamps, gradient limit, neighbour clamping, image size and camera (screen clamps). Gradient
//! use at lookup, samples per pixel and threads do not change records and are not bound.
//! Files are written atomically and read whole: any mismatch rejects the file before a single
//! record is used.
use super::{CacheError, CacheSettings, Record};
use crate::scene::{Geometry, SceneDescription};
use crate::world::World;
use glam::Vec3;
use std::path::Path;

const MAGIC: &[u8; 8] = b"IRRGRADC";
/// Current file version.
pub const VERSION: u32 = 1;
const HEADER_BYTES: usize = 8 + 4 + 4 + 8 + 8 + 8;
const RECORD_BYTES: usize = 4 + 4 * (3 + 3 + 3 + 9 + 9 + 4);

/// 64-bit FNV-1a over bytes: the checksum and fingerprint hash.
#[derive(Clone, Copy, Debug)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    pub fn bytes(&mut self, data: &[u8]) -> &mut Self {
        for &b in data {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.bytes(&v.to_bits().to_le_bytes())
    }
    pub fn vec3(&mut self, v: Vec3) -> &mut Self {
        self.f32(v.x).f32(v.y).f32(v.z)
    }
    pub fn str(&mut self, s: &str) -> &mut Self {
        self.u64(s.len() as u64).bytes(s.as_bytes())
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// Fingerprint of a scene description: counts, per-shape bounds, materials, emission, lights
/// and instance transforms (not every vertex: cheap for huge meshes, and a cache made for a
/// scene whose geometry changed without changing any of these is not detected).
pub fn scene_fingerprint(desc: &SceneDescription) -> u64 {
    let mut h = Fnv64::default();
    let shapes = |h: &mut Fnv64, shapes: &[crate::scene::Shape]| {
        h.u64(shapes.len() as u64);
        for s in shapes {
            match &s.geometry {
                Geometry::Triangles(m) => {
                    let (lo, hi) = m
                        .positions
                        .iter()
                        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
                    h.u64(1).u64(m.positions.len() as u64).u64(m.indices.len() as u64).vec3(lo).vec3(hi);
                    h.u64(m.flip_orientation as u64).u64(m.normals.is_some() as u64);
                }
                Geometry::Sphere { center, radius, flip_orientation } => {
                    h.u64(2).vec3(*center).f32(*radius).u64(*flip_orientation as u64);
                }
            }
            h.u64(s.material as u64).str(&format!("{:?}", s.emission));
        }
    };
    shapes(&mut h, &desc.shapes);
    h.u64(desc.objects.len() as u64);
    for o in &desc.objects {
        shapes(&mut h, &o.shapes);
    }
    h.str(&format!("{:?}", desc.instances));
    h.str(&format!("{:?}", desc.materials.iter().map(|m| m.reflectance).collect::<Vec<_>>()));
    h.str(&format!("{:?}", desc.lights));
    h.finish()
}

/// The scene fingerprint a render binds its cache files to (see the module doc).
pub fn world_fingerprint(world: &World, settings: &CacheSettings) -> u64 {
    let mut h = Fnv64::default();
    h.vec3(world.bounds.0).vec3(world.bounds.1).u64(world.geometry_count() as u64);
    h.str(&format!("{:?}", world.lights.lights)).vec3(world.environment);
    h.u64(settings.scene_fingerprint.unwrap_or(0));
    h.finish()
}

/// The settings fingerprint (see the module doc).
pub fn settings_fingerprint(settings: &CacheSettings, world: &World) -> u64 {
    let s = settings;
    let mut h = Fnv64::default();
    h.str(&format!("{:?}|{:?}|{:?}", s.hemisphere, s.radius, s.order));
    h.u64(s.gather_rays as u64).u64(s.bounces as u64).f32(s.max_error);
    h.f32(s.min_pixel_spacing).f32(s.max_pixel_spacing).f32(s.min_radius).f32(s.max_radius);
    h.u64(s.gradient_limit as u64).u64(s.neighbour_clamp as u64);
    h.u64(world.camera.width() as u64).u64(world.camera.height() as u64);
    h.str(&format!("{:?}", world.camera));
    h.finish()
}

fn put_vec3(out: &mut Vec<u8>, v: Vec3) {
    for c in v.to_array() {
        out.extend_from_slice(&c.to_le_bytes());
    }
}

/// Serialises records (bit-exact) with the header and checksum.
pub fn encode(records: &[Record], scene: u64, settings: u64) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES + records.len() * RECORD_BYTES + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&scene.to_le_bytes());
    out.extend_from_slice(&settings.to_le_bytes());
    out.extend_from_slice(&(records.len() as u64).to_le_bytes());
    for r in records {
        out.extend_from_slice(&r.id.to_le_bytes());
        put_vec3(&mut out, r.position);
        put_vec3(&mut out, r.normal);
        put_vec3(&mut out, r.irradiance);
        r.rotational_gradient.iter().for_each(|g| put_vec3(&mut out, *g));
        r.translational_gradient.iter().for_each(|g| put_vec3(&mut out, *g));
        for v in [r.radius, r.raw_radius, r.min_radius, r.max_radius] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    let sum = Fnv64::default().bytes(&out).finish();
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut b = [0u8; N];
        b.copy_from_slice(&self.data[self.at..self.at + N]);
        self.at += N;
        b
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32(), self.f32())
    }
}

/// Parses and checks a whole file; `path` names it in errors. Nothing is returned unless every
/// check passed: magic, version, exact length, checksum, fingerprints, record sanity.
pub fn decode(data: &[u8], path: &str, scene: u64, settings: u64) -> Result<Vec<Record>, CacheError> {
    let path = path.to_string();
    if data.len() < 8 || &data[..8] != MAGIC {
        return Err(CacheError::NotACacheFile { path });
    }
    if data.len() < HEADER_BYTES + 8 {
        return Err(CacheError::Truncated { path, found: data.len() as u64, expected: (HEADER_BYTES + 8) as u64 });
    }
    let mut r = Reader { data, at: 8 };
    let version = r.u32();
    if version != VERSION {
        return Err(CacheError::Version { path, found: version, expected: VERSION });
    }
    let _reserved = r.u32();
    let (file_scene, file_settings, count) = (r.u64(), r.u64(), r.u64());
    let expected = (count as u128) * RECORD_BYTES as u128 + (HEADER_BYTES + 8) as u128;
    if expected != data.len() as u128 {
        return Err(CacheError::Truncated {
            path,
            found: data.len() as u64,
            expected: expected.min(u64::MAX as u128) as u64,
        });
    }
    let body = data.len() - 8;
    let stored = u64::from_le_bytes(data[body..].try_into().map_err(|_| CacheError::Checksum { path: path.clone() })?);
    if Fnv64::default().bytes(&data[..body]).finish() != stored {
        return Err(CacheError::Checksum { path });
    }
    if file_scene != scene {
        return Err(CacheError::SceneMismatch { path });
    }
    if file_settings != settings {
        return Err(CacheError::SettingsMismatch {
            path,
            what: "hemisphere, gather rays, bounces, error threshold, radius clamps, image size or camera".into(),
        });
    }
    let mut records = Vec::with_capacity(count as usize);
    for index in 0..count as usize {
        let id = r.u32();
        let position = r.vec3();
        let normal = r.vec3();
        let irradiance = r.vec3();
        let rotational_gradient = [r.vec3(), r.vec3(), r.vec3()];
        let translational_gradient = [r.vec3(), r.vec3(), r.vec3()];
        let (radius, raw_radius, min_radius, max_radius) = (r.f32(), r.f32(), r.f32(), r.f32());
        let bad = |message: &str| CacheError::BadRecord { path: path.clone(), index, message: message.into() };
        if id as usize != index {
            return Err(bad("ids out of order"));
        }
        let finite = position.is_finite()
            && irradiance.is_finite()
            && rotational_gradient.iter().chain(&translational_gradient).all(|g| g.is_finite());
        if !finite || (normal.length() - 1.0).abs() > 1e-3 {
            return Err(bad("non-finite values or a non-unit normal"));
        }
        if !(radius > 0.0 && radius.is_finite())
            || raw_radius.is_nan()
            || min_radius.is_nan()
            || max_radius.is_nan()
            || min_radius > max_radius
        {
            return Err(bad("invalid radius"));
        }
        records.push(super::Record {
            id,
            position,
            normal,
            irradiance,
            rotational_gradient,
            translational_gradient,
            radius,
            raw_radius,
            min_radius,
            max_radius,
        });
    }
    Ok(records)
}

/// Writes records to `path` atomically.
pub fn write(path: &Path, records: &[Record], scene: u64, settings: u64) -> Result<(), CacheError> {
    crate::film::write_bytes(path, &encode(records, scene, settings))
        .map_err(|e| CacheError::Io { path: path.display().to_string(), message: e.to_string() })
}

/// Reads and checks a whole cache file.
pub fn read(path: &Path, scene: u64, settings: u64) -> Result<Vec<Record>, CacheError> {
    let name = path.display().to_string();
    let data = std::fs::read(path).map_err(|e| CacheError::Io { path: name.clone(), message: e.to_string() })?;
    decode(&data, &name, scene, settings)
}
