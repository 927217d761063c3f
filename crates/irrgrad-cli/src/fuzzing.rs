//! Byte-level entry points shared by the cargo-fuzz targets (`fuzz/`) and the stable replay in
//! `tests/fuzz_smoke.rs`, so both exercise exactly the same code. Each returns the clean error
//! message (or `Ok`) and must never panic, hang or allocate without bound. None reads a file.
use std::path::Path;

/// The source path pbrt text is parsed as: a folder that does not exist, and file access is off
/// anyway, so `Include "../../etc/passwd"` reads nothing.
pub const PBRT_SOURCE: &str = "/nonexistent-irrgrad-fuzz/scene.pbrt";

/// pbrt tokenizer + parser (+ the renderability checks), with Include/Import/plymesh refused.
pub fn pbrt_parse(data: &[u8]) -> Result<(), String> {
    let desc = irrgrad::scene::pbrt::parse_bytes_no_files(data, Path::new(PBRT_SOURCE)).map_err(|e| e.to_string())?;
    let _ = desc.triangle_count();
    draw_filter_offsets(&desc);
    irrgrad::scene::pbrt::check_renderable(&desc).map_err(|e| e.to_string())
}

/// Builds the scene's pixel filter and draws offsets across [0, 1)²: any filter a loader
/// accepts must give finite offsets weighing ±1, and shares of a pixel that sum to 1 however
/// its samples' signs fall (a panic is a finding).
fn draw_filter_offsets(desc: &irrgrad::scene::SceneDescription) {
    let filter = irrgrad::pixel_filter::PixelFilter::new(&desc.film.filter);
    for u in [0.0, 1e-7, 0.25, 0.5, 0.75, 0.999_999_9] {
        let offset = filter.offset(glam::Vec2::splat(u));
        assert!(offset.is_finite(), "{:?} drew {offset} from {u}", desc.film.filter);
        let weight = filter.weight_at(offset);
        assert!(weight == 1.0 || weight == -1.0, "{:?} weighed {offset} {weight}", desc.film.filter);
    }
    if filter.is_signed() {
        // Every split of four samples into signs gives shares that sum to 1.
        for negative in 0..=4 {
            let mean = filter.pixel_mean(4 - negative, negative);
            let sum = (0..4).map(|s| mean.share(if s < negative { -1.0 } else { 1.0 })).sum::<f32>();
            assert!((sum - 1.0).abs() < 1e-5, "{:?}: {mean:?} shares sum to {sum}", desc.film.filter);
        }
    }
}

/// The source path Mitsuba XML is parsed as (file access is off: includes, meshes and bitmaps
/// are errors).
pub const MITSUBA_SOURCE: &str = "/nonexistent-irrgrad-fuzz/scene.xml";

/// Mitsuba XML parser and builder (+ the renderability checks), reading no file.
pub fn mitsuba_xml(data: &[u8]) -> Result<(), String> {
    let desc =
        irrgrad::scene::mitsuba::parse_bytes_no_files(data, Path::new(MITSUBA_SOURCE)).map_err(|e| e.to_string())?;
    let _ = desc.triangle_count();
    draw_filter_offsets(&desc);
    irrgrad::scene::mitsuba::check_renderable(&desc).map_err(|e| e.to_string())
}

/// The PLY parser, then the checks a bare mesh scene gets.
pub fn ply(data: &[u8]) -> Result<(), String> {
    let (mesh, _) = irrgrad::scene::ply::parse_with_warnings(data)?;
    irrgrad::scene::check_triangles(Path::new("fuzz.ply"), &mesh).map_err(|e| e.to_string())
}

/// The OBJ parser (no `mtllib` lookups), then the checks a bare mesh scene gets.
pub fn obj(data: &[u8]) -> Result<(), String> {
    let mesh = irrgrad::scene::obj::parse(data)?;
    irrgrad::scene::check_triangles(Path::new("fuzz.obj"), &mesh).map_err(|e| e.to_string())
}

/// Decompressed-size limit of the `gzip` target. The real one ([`irrgrad::scene::gunzip_limit`]) lets a
/// 64 KiB input inflate to 64 MiB, which takes seconds under ASan: legitimate throughput, not a
/// hang, but past libFuzzer's 1 s timeout. The same code with a smaller limit keeps the timeout
/// meaningful for decoder pathologies.
pub const GZIP_FUZZ_LIMIT: u64 = 4 << 20;

/// Bounded gunzip of a `.gz` input (a gzip bomb must be refused, not decompressed).
pub fn gzip(data: &[u8]) -> Result<(), String> {
    let out = irrgrad::scene::read_bounded_with_limit(data, Path::new("fuzz.gz"), GZIP_FUZZ_LIMIT)
        .map_err(|e| e.to_string())?;
    if out.len() as u64 > GZIP_FUZZ_LIMIT {
        panic!("read_bounded returned {} bytes, over its limit", out.len());
    }
    Ok(())
}

/// The irradiance-cache file decoder: as given (an empty binding), then with the header's own
/// binding and a correct checksum, so the fuzzer reaches the record checks behind them.
pub fn cache_file(data: &[u8]) -> Result<(), String> {
    use irrgrad::cache::file::{binding_of, decode, Binding};
    use irrgrad_math::fingerprint::Fnv64;
    let first = decode(data, "fuzz.cache", &Binding::default()).map(|_| ()).map_err(|e| e.to_string());
    let Ok(binding) = binding_of(data, "fuzz.cache") else { return first };
    let mut fixed = data.to_vec();
    let body = fixed.len() - 8;
    let sum = Fnv64::default().bytes(&fixed[..body]).finish();
    fixed[body..].copy_from_slice(&sum.to_le_bytes());
    decode(&fixed, "fuzz.cache", &binding).map(|_| ()).map_err(|e| e.to_string())
}

/// Limits of the glTF targets: no file access (external buffers and images are refused), small
/// images, and a tighter triangle budget so a 64 KiB input stays well inside libFuzzer's 1 s
/// and 1 GiB.
fn gltf_options() -> irrgrad::scene::gltf::ParseOptions {
    irrgrad::scene::gltf::ParseOptions { files: false, max_texels: 1 << 16, triangles_per_byte: 4 }
}

/// The glTF loader on a `.gltf` JSON document (a GLB magic is refused here: the `glb` target
/// covers the container), then the checks a whole scene gets.
pub fn gltf(data: &[u8]) -> Result<(), String> {
    if data.starts_with(b"glTF") {
        return Err("a GLB (the glb target reads those)".into());
    }
    gltf_scene(data, "/nonexistent-irrgrad-fuzz/scene.gltf")
}

/// The glTF loader on `.glb` bytes (the container, its JSON chunk, the BIN chunk), then the
/// checks a whole scene gets.
pub fn glb(data: &[u8]) -> Result<(), String> {
    if !data.starts_with(b"glTF") {
        return Err("not a GLB (no magic)".into());
    }
    gltf_scene(data, "/nonexistent-irrgrad-fuzz/scene.glb")
}

fn gltf_scene(data: &[u8], source: &str) -> Result<(), String> {
    use irrgrad::scene::gltf;
    let mut desc = gltf::parse(data, Path::new(source), &gltf_options()).map_err(|e| e.to_string())?;
    let _ = desc.triangle_count();
    for choice in ["0", "1", "x"] {
        let _ = irrgrad::scene::select_camera(&mut desc, choice);
    }
    irrgrad::scene::check_renderable(&desc, gltf::LIGHT_SOURCES).map_err(|e| e.to_string())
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
    ("gltf", gltf),
    ("glb", glb),
];
