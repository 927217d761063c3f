//! Byte-level entry points shared by the cargo-fuzz targets (`fuzz/`) and the stable replay in
//! `tests/fuzz_smoke.rs`, so both exercise exactly the same code. Each returns the clean error
//! message (or `Ok`) and must never panic, hang or allocate without bound. None reads a file.
use std::path::Path;

/// The source path pbrt text is parsed as: a folder that does not exist, and file access is off
/// anyway, so `Include "../../etc/passwd"` reads nothing.
pub const PBRT_SOURCE: &str = "/nonexistent-irrgrad-fuzz/scene.pbrt";

/// pbrt tokenizer + parser (+ the renderability checks), with Include/Import/plymesh refused.
pub fn pbrt_parse(data: &[u8]) -> Result<(), String> {
    let desc = crate::scene::pbrt::parse_bytes_no_files(data, Path::new(PBRT_SOURCE)).map_err(|e| e.to_string())?;
    let _ = desc.triangle_count();
    crate::scene::pbrt::check_renderable(&desc).map_err(|e| e.to_string())
}

/// The source path Mitsuba XML is parsed as (file access is off: includes, meshes and bitmaps
/// are errors).
pub const MITSUBA_SOURCE: &str = "/nonexistent-irrgrad-fuzz/scene.xml";

/// Mitsuba XML parser and builder (+ the renderability checks), reading no file.
pub fn mitsuba_xml(data: &[u8]) -> Result<(), String> {
    let desc =
        crate::scene::mitsuba::parse_bytes_no_files(data, Path::new(MITSUBA_SOURCE)).map_err(|e| e.to_string())?;
    let _ = desc.triangle_count();
    crate::scene::pbrt::check_renderable(&desc).map_err(|e| e.to_string())
}

/// The PLY parser, then the checks a bare mesh scene gets.
pub fn ply(data: &[u8]) -> Result<(), String> {
    let (mesh, _) = crate::scene::ply::parse_with_warnings(data)?;
    crate::scene::check_triangles(Path::new("fuzz.ply"), &mesh).map_err(|e| e.to_string())
}

/// The OBJ parser (no `mtllib` lookups), then the checks a bare mesh scene gets.
pub fn obj(data: &[u8]) -> Result<(), String> {
    let mesh = crate::scene::obj::parse(data)?;
    crate::scene::check_triangles(Path::new("fuzz.obj"), &mesh).map_err(|e| e.to_string())
}

/// Decompressed-size limit of the `gzip` target. The real one ([`crate::scene::gunzip_limit`]) lets a
/// 64 KiB input inflate to 64 MiB, which takes seconds under ASan: legitimate throughput, not a
/// hang, but past libFuzzer's 1 s timeout. The same code with a smaller limit keeps the timeout
/// meaningful for decoder pathologies.
pub const GZIP_FUZZ_LIMIT: u64 = 4 << 20;

/// Bounded gunzip of a `.gz` input (a gzip bomb must be refused, not decompressed).
pub fn gzip(data: &[u8]) -> Result<(), String> {
    let out = crate::scene::read_bounded_with_limit(data, Path::new("fuzz.gz"), GZIP_FUZZ_LIMIT)
        .map_err(|e| e.to_string())?;
    if out.len() as u64 > GZIP_FUZZ_LIMIT {
        panic!("read_bounded returned {} bytes, over its limit", out.len());
    }
    Ok(())
}

/// The irradiance-cache file decoder: as given (fingerprints 0), then with the header's own
/// fingerprints and a correct checksum, so the fuzzer reaches the record checks behind them.
pub fn cache_file(data: &[u8]) -> Result<(), String> {
    use crate::cache::file::{decode, Binding, HEADER_BYTES};
    use crate::fingerprint::Fnv64;
    let first = decode(data, "fuzz.cache", &Binding::NONE).map(|_| ()).map_err(|e| e.to_string());
    if data.len() < HEADER_BYTES + 8 {
        return first;
    }
    let scene = u64::from_le_bytes(data[16..24].try_into().unwrap_or_default());
    let settings = u64::from_le_bytes(data[24..32].try_into().unwrap_or_default());
    let label = String::from_utf8_lossy(&data[32..64]).trim_end_matches('\0').to_string();
    let binding = Binding { scene, settings, code_path: &label };
    let mut fixed = data.to_vec();
    let body = fixed.len() - 8;
    let sum = Fnv64::default().bytes(&fixed[..body]).finish();
    fixed[body..].copy_from_slice(&sum.to_le_bytes());
    decode(&fixed, "fuzz.cache", &binding).map(|_| ()).map_err(|e| e.to_string())
}

/// One entry point: bytes in, the clean error (or `Ok`) out.
pub type Target = fn(&[u8]) -> Result<(), String>;

/// Every target by name, for replaying a corpus folder per target.
pub const TARGETS: &[(&str, Target)] = &[
    ("pbrt_parse", pbrt_parse),
    ("mitsuba_xml", mitsuba_xml),
    ("ply", ply),
    ("obj", obj),
    ("gzip", gzip),
    ("cache_file", cache_file),
];
