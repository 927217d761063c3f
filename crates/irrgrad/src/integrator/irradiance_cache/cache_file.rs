//! Binding cache files to a world and reading them safely (the format is [`crate::cache::file`]).
use crate::cache::{file, CacheSettings};
use crate::world::World;
use irrgrad_math::fingerprint::Fnv64;

/// The scene fingerprint cache files are bound to: the description's fingerprint, the world's
/// bounds, geometry count, lights and environment.
pub fn world_fingerprint(world: &World) -> u64 {
    let mut h = Fnv64::default();
    h.vec3(world.bounds.0).vec3(world.bounds.1).u64(world.geometry_count() as u64);
    h.of(&world.lights.lights);
    world.environment.fingerprint(&mut h);
    h.u64(world.scene_fingerprint);
    h.finish()
}

/// The settings cache files are bound to: every setting that makes a record wrong, the image
/// size and the camera (the screen-space clamps depend on them).
pub fn binding_settings(settings: &CacheSettings, world: &World) -> Vec<(String, String)> {
    let mut out = settings.binding();
    out.push(("width".into(), world.camera.width().to_string()));
    out.push(("height".into(), world.camera.height().to_string()));
    out.push(("camera".into(), world.camera.binding_text()));
    out
}

/// What cache files of this world and settings are bound to.
pub fn binding(settings: &CacheSettings, world: &World) -> file::Binding {
    file::Binding {
        scene: world_fingerprint(world),
        settings: binding_settings(settings, world),
        code_path: world.code_path().to_string(),
    }
}

/// Largest cache file read (16 M records): a bigger one is refused before it is read.
const MAX_CACHE_FILE_BYTES: u64 = 16 << 20 << 7;

/// Reads a cache file whole, refusing what is not a regular file or is larger than any cache
/// file this build writes (so `/dev/zero` or a FIFO cannot exhaust memory).
pub(super) fn read_cache_file(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    use std::io::{Error, ErrorKind, Read};
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(Error::new(ErrorKind::InvalidInput, "not a regular file"));
    }
    if meta.len() > MAX_CACHE_FILE_BYTES {
        return Err(Error::new(ErrorKind::InvalidData, format!("{} bytes is larger than any cache file", meta.len())));
    }
    let mut data = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?.take(MAX_CACHE_FILE_BYTES + 1).read_to_end(&mut data)?;
    Ok(data)
}
