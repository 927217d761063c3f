//! Cache files: every record, bit-exact, bound to the scene and to the settings that change
//! records.
//!
//! Layout (little-endian):
//! ```text
//! magic "IRRGRADC" | version u32 | flags u32 | scene fingerprint u64 | settings fingerprint u64
//! | code path (32 bytes: ASCII, NUL-padded) | record count u64 | count × 128-byte records
//! | [flags bit 0: count × 16-byte ellipses]
//! | FNV-1a-64 checksum of all preceding bytes
//! ```
//! A record is id u32, position, normal, irradiance (3 f32 each), rotational and translational
//! gradients (9 f32 each), radius, raw radius, min radius, max radius (f32). An ellipse (Hessian
//! error control, §3.7) is the major axis (3 f32) and the minor radius (f32); all zero for a
//! circular record. Version 2 added the flags and the ellipse section; a file of circular
//! records only has no ellipse section and the same record bytes as version 1.
//!
//! The two fingerprints are the caller's: the integrator binds a file to the scene (the world's
//! [`crate::scene::scene_fingerprint`], bounds, lights) and to the settings that change
//! records (those whose spec `binds_cache`, plus the image size and camera). [`decode`] checks
//! everything — magic, version, exact length, checksum, fingerprints, record sanity — before a
//! single record is returned.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::{CacheError, Record};
use crate::fingerprint::Fnv64;
use glam::Vec3;

const MAGIC: &[u8; 8] = b"IRRGRADC";
/// Current file version (2: flags and the ellipse section; 3: the code path).
pub const VERSION: u32 = 3;
/// Bytes of the code-path label.
pub const CODE_PATH_BYTES: usize = 32;
/// Flags bit 0: the ellipse section is present.
const FLAG_ELLIPSES: u32 = 1;
const ELLIPSE_BYTES: usize = 16;
/// Bytes before the first record.
pub const HEADER_BYTES: usize = 8 + 4 + 4 + 8 + 8 + CODE_PATH_BYTES + 8;
const RECORD_BYTES: usize = 4 + 4 * (3 + 3 + 3 + 9 + 9 + 4);

fn put_vec3(out: &mut Vec<u8>, v: Vec3) {
    for c in v.to_array() {
        out.extend_from_slice(&c.to_le_bytes());
    }
}

/// What a cache file is bound to: it is read only where all three match.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding<'a> {
    pub scene: u64,
    pub settings: u64,
    /// The ray tracer's code path as text (at most 32 ASCII bytes; longer is cut).
    pub code_path: &'a str,
}

impl Binding<'_> {
    /// No binding (record blobs inside other files, which carry their own).
    pub const NONE: Binding<'static> = Binding { scene: 0, settings: 0, code_path: "" };
}

/// A code path as its fixed-size label: its ASCII bytes, cut at 32, NUL-padded.
pub fn code_path_label(text: &str) -> [u8; CODE_PATH_BYTES] {
    let mut label = [0u8; CODE_PATH_BYTES];
    for (slot, b) in label.iter_mut().zip(text.bytes().filter(u8::is_ascii)) {
        *slot = b;
    }
    label
}

/// Serialises records (bit-exact) with the header and checksum.
pub fn encode(records: &[Record], binding: &Binding) -> Vec<u8> {
    let ellipses = records.iter().any(|r| r.is_elliptical());
    let mut out = Vec::with_capacity(HEADER_BYTES + records.len() * (RECORD_BYTES + ELLIPSE_BYTES) + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(if ellipses { FLAG_ELLIPSES } else { 0 }).to_le_bytes());
    out.extend_from_slice(&binding.scene.to_le_bytes());
    out.extend_from_slice(&binding.settings.to_le_bytes());
    out.extend_from_slice(&code_path_label(binding.code_path));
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
    if ellipses {
        for r in records {
            put_vec3(&mut out, r.axis);
            out.extend_from_slice(&r.minor_radius.to_le_bytes());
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
pub fn decode(data: &[u8], path: &str, binding: &Binding) -> Result<Vec<Record>, CacheError> {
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
    let flags = r.u32();
    if flags & !FLAG_ELLIPSES != 0 {
        return Err(CacheError::Flags { path, flags });
    }
    let ellipses = flags & FLAG_ELLIPSES != 0;
    let (file_scene, file_settings) = (r.u64(), r.u64());
    let file_code_path: [u8; CODE_PATH_BYTES] = r.take();
    let count = r.u64();
    let per_record = RECORD_BYTES + if ellipses { ELLIPSE_BYTES } else { 0 };
    let expected = (count as u128) * per_record as u128 + (HEADER_BYTES + 8) as u128;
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
    if file_scene != binding.scene {
        return Err(CacheError::SceneMismatch { path });
    }
    if file_code_path != code_path_label(binding.code_path) {
        let found = String::from_utf8_lossy(&file_code_path).trim_end_matches('\0').to_string();
        return Err(CacheError::CodePathMismatch { path, found, expected: binding.code_path.into() });
    }
    if file_settings != binding.settings {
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
            axis: Vec3::ZERO,
            minor_radius: 0.0,
        });
    }
    if ellipses {
        for (index, rec) in records.iter_mut().enumerate() {
            let (axis, minor) = (r.vec3(), r.f32());
            let circular = axis == Vec3::ZERO && minor == 0.0;
            let elliptical = (axis.length() - 1.0).abs() <= 1e-3
                && axis.dot(rec.normal).abs() <= 1e-3
                && minor > 0.0
                && minor.is_finite()
                && minor <= rec.radius;
            if !(circular || elliptical) {
                let message = "invalid ellipse (axis not a unit tangent, or minor radius outside (0, radius])".into();
                return Err(CacheError::BadRecord { path, index, message });
            }
            rec.axis = axis;
            rec.minor_radius = minor;
        }
    }
    Ok(records)
}
