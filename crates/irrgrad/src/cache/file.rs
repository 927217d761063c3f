//! Cache files: every record, bit-exact, bound to the scene, to the settings that make a record
//! wrong and to the ray tracer's code path.
//!
//! Layout (little-endian):
//! ```text
//! magic "IRRGRADC" | version u32 | flags u32 | scene fingerprint u64
//! | code path (32 bytes: ASCII, NUL-padded) | settings length u32 | settings (UTF-8 `name=value`
//! lines) | record count u64 | count × 128-byte records | [flags bit 0: count × 16-byte ellipses]
//! | FNV-1a-64 checksum of all preceding bytes
//! ```
//! A record is id u32, position, normal, irradiance (3 f32 each), rotational and translational
//! gradients (9 f32 each), radius, raw radius, min radius, max radius (f32). An ellipse (Hessian
//! error control, §3.7) is the major axis (3 f32) and the minor radius (f32); all zero for a
//! circular record. Version 2 added the flags and the ellipse section. Version 3 added the code
//! path and stores the binding settings by name instead of as one fingerprint, so a refused file
//! says which setting differs.
//!
//! The [`Binding`] is the caller's: the integrator binds a file to the scene (the world's
//! [`crate::scene::scene_fingerprint`], bounds, lights), to the settings that make a record
//! wrong when they differ (those whose spec `binds_cache`, plus the image size and camera; not
//! the fill order, which decides where records go, not what they hold) and to the ray tracer's
//! code path (e.g. `Embree 3.13.5 avx2`: another one rounds hits differently, so the file's
//! records are not those this run would make; `docs/portability.md`). [`decode`] checks
//! everything — magic, version, exact length, checksum, binding, record sanity — before a single
//! record is returned.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::{CacheError, Record};
use glam::Vec3;
use irrgrad_math::fingerprint::Fnv64;

const MAGIC: &[u8; 8] = b"IRRGRADC";
/// Current file version (2: flags and the ellipse section; 3: the code path).
pub const VERSION: u32 = 3;
/// Bytes of the code-path label.
pub const CODE_PATH_BYTES: usize = 32;
/// Flags bit 0: the ellipse section is present.
const FLAG_ELLIPSES: u32 = 1;
const ELLIPSE_BYTES: usize = 16;
/// Bytes of the fixed part of the header: magic, version, flags, scene, code path, settings
/// length.
const FIXED_HEADER_BYTES: usize = 8 + 4 + 4 + 8 + CODE_PATH_BYTES + 4;
/// Longest settings section read (a corrupt length is refused before anything is allocated).
const MAX_SETTINGS_BYTES: usize = 1 << 16;
const RECORD_BYTES: usize = 4 + 4 * (3 + 3 + 3 + 9 + 9 + 4);

fn put_vec3(out: &mut Vec<u8>, v: Vec3) {
    for c in v.to_array() {
        out.extend_from_slice(&c.to_le_bytes());
    }
}

/// What a cache file is bound to: it is read only where all three match.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Binding {
    pub scene: u64,
    /// `(name, value)` of every setting whose change makes a record wrong.
    pub settings: Vec<(String, String)>,
    /// The ray tracer's code path as text (at most 32 ASCII bytes; longer is cut).
    pub code_path: String,
}

impl Binding {
    /// The settings section: one `name=value` line each.
    fn settings_text(&self) -> String {
        self.settings.iter().map(|(k, v)| format!("{k}={v}\n")).collect()
    }

    /// The settings that differ from `file`'s, as "name value in the file (here value)" parts.
    fn differences(&self, file: &Binding) -> Vec<String> {
        let look = |b: &Binding, k: &str| b.settings.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
        let mut names: Vec<&String> = self.settings.iter().chain(&file.settings).map(|(k, _)| k).collect();
        names.sort();
        names.dedup();
        names
            .into_iter()
            .filter_map(|k| {
                let (there, here) = (look(file, k), look(self, k));
                (there != here).then(|| {
                    let show = |v: Option<String>| v.unwrap_or_else(|| "unset".into());
                    format!("{k} {} in the file (here {})", show(there), show(here))
                })
            })
            .collect()
    }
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
    let mut out = Vec::with_capacity(FIXED_HEADER_BYTES + 4096 + records.len() * (RECORD_BYTES + ELLIPSE_BYTES) + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(if ellipses { FLAG_ELLIPSES } else { 0 }).to_le_bytes());
    out.extend_from_slice(&binding.scene.to_le_bytes());
    out.extend_from_slice(&code_path_label(&binding.code_path));
    let settings = binding.settings_text();
    out.extend_from_slice(&(settings.len() as u32).to_le_bytes());
    out.extend_from_slice(settings.as_bytes());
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

/// A file's header: its flags, binding and record count, and where the records start.
struct Header {
    ellipses: bool,
    binding: Binding,
    count: u64,
    records_at: usize,
}

/// Reads and checks the header: magic, version, flags, a settings section inside the file.
fn read_header(data: &[u8], path: &str) -> Result<Header, CacheError> {
    let path = path.to_string();
    if data.len() < 8 || &data[..8] != MAGIC {
        return Err(CacheError::NotACacheFile { path });
    }
    let truncated =
        |path, expected: usize| CacheError::Truncated { path, found: data.len() as u64, expected: expected as u64 };
    if data.len() < FIXED_HEADER_BYTES + 16 {
        return Err(truncated(path, FIXED_HEADER_BYTES + 16));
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
    let scene = r.u64();
    let label: [u8; CODE_PATH_BYTES] = r.take();
    let settings_len = r.u32() as usize;
    let records_at = FIXED_HEADER_BYTES + settings_len + 8;
    if settings_len > MAX_SETTINGS_BYTES || data.len() < records_at + 8 {
        return Err(truncated(path, records_at + 8));
    }
    let bad = |message: String| CacheError::BadHeader { path: path.clone(), message };
    let text = std::str::from_utf8(&data[FIXED_HEADER_BYTES..FIXED_HEADER_BYTES + settings_len])
        .map_err(|_| bad("its settings are not UTF-8 text".into()))?;
    let mut settings = Vec::new();
    for line in text.lines() {
        let (k, v) = line.split_once('=').ok_or_else(|| bad(format!("a setting without '=': {line:?}")))?;
        settings.push((k.to_string(), v.to_string()));
    }
    r.at = FIXED_HEADER_BYTES + settings_len;
    let count = r.u64();
    let code_path = String::from_utf8_lossy(&label).trim_end_matches('\0').to_string();
    let binding = Binding { scene, settings, code_path };
    Ok(Header { ellipses: flags & FLAG_ELLIPSES != 0, binding, count, records_at })
}

/// The binding a file records (for tools that show or re-use it); its header is checked.
pub fn binding_of(data: &[u8], path: &str) -> Result<Binding, CacheError> {
    Ok(read_header(data, path)?.binding)
}

/// Parses and checks a whole file; `path` names it in errors. Nothing is returned unless every
/// check passed: magic, version, exact length, checksum, binding, record sanity.
pub fn decode(data: &[u8], path: &str, binding: &Binding) -> Result<Vec<Record>, CacheError> {
    let Header { ellipses, binding: file, count, records_at } = read_header(data, path)?;
    let path = path.to_string();
    let per_record = RECORD_BYTES + if ellipses { ELLIPSE_BYTES } else { 0 };
    let expected = (count as u128) * per_record as u128 + (records_at + 8) as u128;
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
    if file.scene != binding.scene {
        return Err(CacheError::SceneMismatch { path });
    }
    if code_path_label(&file.code_path) != code_path_label(&binding.code_path) {
        return Err(CacheError::CodePathMismatch { path, found: file.code_path, expected: binding.code_path.clone() });
    }
    let differences = binding.differences(&file);
    if !differences.is_empty() {
        return Err(CacheError::SettingsMismatch { path, what: differences.join(", ") });
    }
    let mut r = Reader { data, at: records_at };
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

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: u32, elliptical: bool) -> Record {
        let f = id as f32;
        Record {
            id,
            position: Vec3::new(f, -0.5 * f, 1.0 / (1.0 + f)),
            normal: Vec3::Z,
            irradiance: Vec3::new(0.1, 0.2, 0.3) * (1.0 + f),
            rotational_gradient: [Vec3::new(0.01, -0.02, 0.0), Vec3::X * f, Vec3::Y * 1e-7],
            translational_gradient: [Vec3::new(-3.0, 4.0, 0.0), Vec3::ZERO, Vec3::X * f32::MIN_POSITIVE],
            radius: 2.0,
            raw_radius: 2.5,
            min_radius: 0.5,
            max_radius: 2.0,
            axis: if elliptical { Vec3::X } else { Vec3::ZERO },
            minor_radius: if elliptical { 1.25 } else { 0.0 },
        }
    }

    fn binding() -> Binding {
        Binding {
            scene: 0x1234_5678_9abc_def0,
            settings: vec![("error".into(), "0.1".into()), ("gather-rays".into(), "1024".into())],
            code_path: "Embree 3.13.5 avx2".into(),
        }
    }

    /// Records come back bit for bit, circular and elliptical, and re-encode to the same bytes.
    #[test]
    fn records_round_trip_bit_exact() {
        for elliptical in [false, true] {
            let records: Vec<Record> = (0..5).map(|i| record(i, elliptical && i % 2 == 0)).collect();
            let bytes = encode(&records, &binding());
            let back = decode(&bytes, "c", &binding()).unwrap();
            assert_eq!(back, records);
            assert_eq!(encode(&back, &binding()), bytes);
            assert_eq!(binding_of(&bytes, "c").unwrap(), binding());
        }
        // A file of circular records has no ellipse section.
        let circular = encode(&[record(0, false)], &binding());
        let elliptical = encode(&[record(0, true)], &binding());
        assert_eq!(elliptical.len() - circular.len(), ELLIPSE_BYTES);
    }

    /// Every cut of a file is refused as truncated (or not a cache file), never read.
    #[test]
    fn every_truncation_is_refused() {
        let bytes = encode(&[record(0, true), record(1, false)], &binding());
        for cut in 0..bytes.len() {
            match decode(&bytes[..cut], "c", &binding()) {
                Err(CacheError::Truncated { .. } | CacheError::NotACacheFile { .. }) => {}
                other => panic!("cut at {cut}: {other:?}"),
            }
        }
    }

    /// A flipped bit anywhere is caught: by the checksum, or by an earlier header check.
    #[test]
    fn every_flipped_bit_is_refused() {
        let bytes = encode(&[record(0, true)], &binding());
        for at in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[at] ^= 0x04;
            assert!(decode(&bad, "c", &binding()).is_err(), "byte {at} flipped was read");
        }
    }

    /// Each part of the binding is checked, and a settings difference is named with both values.
    #[test]
    fn bindings_are_checked_and_differences_named() {
        let bytes = encode(&[record(0, false)], &binding());
        let scene = Binding { scene: 1, ..binding() };
        assert!(matches!(decode(&bytes, "c", &scene), Err(CacheError::SceneMismatch { .. })));
        let path = Binding { code_path: "Embree 3.13.5 sse4.2".into(), ..binding() };
        let e = decode(&bytes, "c", &path).unwrap_err().to_string();
        assert!(e.contains("made with Embree 3.13.5 avx2") && e.contains("traces with Embree 3.13.5 sse4.2"), "{e}");
        let mut settings = binding();
        settings.settings[1].1 = "256".into();
        settings.settings.push(("bounces".into(), "2".into()));
        let e = decode(&bytes, "c", &settings).unwrap_err().to_string();
        assert!(e.ends_with("bounces unset in the file (here 2), gather-rays 1024 in the file (here 256)"), "{e}");
    }

    /// Records that could not have been written are refused by index.
    #[test]
    fn insane_records_are_refused_by_index() {
        type Spoil = fn(&mut Record);
        let cases: [(&str, Spoil); 4] = [
            ("non-unit normal", |r| r.normal = Vec3::splat(1.0)),
            ("NaN irradiance", |r| r.irradiance.y = f32::NAN),
            ("zero radius", |r| r.radius = 0.0),
            ("minor radius above the major", |r| r.minor_radius = 3.0),
        ];
        for (what, spoil) in cases {
            let mut records = vec![record(0, true), record(1, true)];
            spoil(&mut records[1]);
            match decode(&encode(&records, &binding()), "c", &binding()) {
                Err(CacheError::BadRecord { index: 1, .. }) => {}
                other => panic!("{what}: {other:?}"),
            }
        }
    }

    /// Another version, unknown flags and a settings section that is not `name=value` text are
    /// refused before any record is read.
    #[test]
    fn bad_headers_are_refused() {
        let bytes = encode(&[record(0, false)], &binding());
        let reseal = |mut b: Vec<u8>| {
            let body = b.len() - 8;
            let sum = Fnv64::default().bytes(&b[..body]).finish();
            b[body..].copy_from_slice(&sum.to_le_bytes());
            b
        };
        let mut v = bytes.clone();
        v[8..12].copy_from_slice(&2u32.to_le_bytes());
        assert!(matches!(decode(&reseal(v), "c", &binding()), Err(CacheError::Version { found: 2, .. })));
        let mut f = bytes.clone();
        f[12] = 0x80;
        assert!(matches!(decode(&reseal(f), "c", &binding()), Err(CacheError::Flags { .. })));
        let mut s = bytes.clone();
        let at = FIXED_HEADER_BYTES + "error".len();
        s[at] = b':';
        assert!(matches!(decode(&reseal(s), "c", &binding()), Err(CacheError::BadHeader { .. })));
        let mut huge = bytes;
        huge[FIXED_HEADER_BYTES - 4..FIXED_HEADER_BYTES].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(decode(&reseal(huge), "c", &binding()), Err(CacheError::Truncated { .. })));
    }
}
