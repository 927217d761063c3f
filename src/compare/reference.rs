//! The comparison's reference image: a path-traced render cached in the output folder under a
//! key (scene file, scene fingerprint, camera, resolution, spp, bounces), or an EXR the user
//! gives. Also a reader for every layer of an EXR (the stock reader only returns RGB), so a
//! reference written by irrgrad with AOVs provides its `indirect` buffer.
use super::CompareError as Error;
use crate::film::Film;
use crate::fingerprint::Fnv64;
use crate::integrator::irradiance_cache::scene_fingerprint;
use crate::integrator::path::PathIntegrator;
use crate::integrator::{Integrator, RenderOptions};
use crate::sampler::Sampler;
use crate::settings::Choice;
use crate::world::World;
use glam::Vec3;
use serde::Serialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// File names of the cached reference inside the output folder.
pub const REFERENCE_EXR: &str = "reference.exr";
pub const REFERENCE_KEY: &str = "reference.json";
/// Bumped when the reference's meaning changes (e.g. its layers), so old caches re-render.
const KEY_VERSION: u32 = 1;

/// Where the reference came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceOrigin {
    /// Path-traced by this run (and cached for the next).
    Rendered,
    /// Read back from the output folder: its key matched.
    Cached,
    /// The user's `--reference` file.
    File,
}

/// The reference image plus how it was obtained.
pub struct Reference {
    pub film: Film,
    pub origin: ReferenceOrigin,
    /// Path of the EXR it was read from or written to.
    pub path: PathBuf,
    /// Samples per pixel (unknown for a user file).
    pub spp: Option<u32>,
    /// Render time of this run (0 when cached, unknown for a user file).
    pub seconds: Option<f64>,
}

impl Reference {
    /// The reference's indirect-only buffer, when it has one.
    pub fn indirect(&self) -> Option<&[Vec3]> {
        self.film.rgb_layer("indirect")
    }
}

/// What identifies a rendered reference: if any of it changes, the cache is stale.
pub fn cache_key(scene: &Path, world: &World, spp: u32, bounces: u32, sampler: Sampler) -> Value {
    let canonical = scene.canonicalize().unwrap_or_else(|_| scene.to_path_buf());
    let meta = std::fs::metadata(scene).ok();
    let mtime_ns = meta
        .as_ref()
        .and_then(|m| m.modified().ok())
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map(|d| d.as_nanos() as u64);
    let camera = Fnv64::default().str(&format!("{:?}", world.camera)).finish();
    json!({
        "version": KEY_VERSION,
        "scene": canonical.display().to_string(),
        "scene_bytes": meta.map(|m| m.len()),
        "scene_mtime_ns": mtime_ns,
        "scene_fingerprint": format!("{:016x}", world.scene_fingerprint),
        "world_fingerprint": format!("{:016x}", scene_fingerprint(world)),
        "camera": format!("{camera:016x}"),
        "resolution": [world.camera.width(), world.camera.height()],
        "integrator": "path",
        "spp": spp,
        "max_bounces": bounces,
        "sampler": sampler.kind.name(),
        "seed": sampler.seed,
    })
}

/// The cached reference in `dir` if its key equals `key` and its EXR reads back at the right
/// size with an indirect layer; `None` means "render it".
fn cached(dir: &Path, key: &Value) -> Option<Film> {
    let text = std::fs::read_to_string(dir.join(REFERENCE_KEY)).ok()?;
    let stored: Value = serde_json::from_str(&text).ok()?;
    if &stored != key {
        return None;
    }
    let film = Film::read_exr(&dir.join(REFERENCE_EXR)).ok()?;
    let (w, h) = (key["resolution"][0].as_u64()?, key["resolution"][1].as_u64()?);
    (film.width as u64 == w && film.height as u64 == h && film.rgb_layer("indirect").is_some()).then_some(film)
}

/// The path-traced reference for `world` with `opts` (path tracer, AOVs on): reused from `dir`
/// when its key matches, else rendered and written with its key (EXR first, key last, so an
/// interrupted write never leaves a key that vouches for a missing image).
pub fn render_or_reuse(
    dir: &Path,
    scene: &Path,
    world: &World,
    path_tracer: &PathIntegrator,
    opts: &RenderOptions,
) -> Result<Reference, Error> {
    let (spp, bounces) = (opts.spp, path_tracer.max_bounces);
    let key = cache_key(scene, world, spp, bounces, opts.sampler);
    let path = dir.join(REFERENCE_EXR);
    if let Some(film) = cached(dir, &key) {
        return Ok(Reference { film, origin: ReferenceOrigin::Cached, path, spp: Some(spp), seconds: Some(0.0) });
    }
    let _ = std::fs::remove_file(dir.join(REFERENCE_KEY));
    let output = path_tracer.render(world, &RenderOptions { aov: true, ..opts.clone() })?;
    output.film.write_exr(&path)?;
    let text = serde_json::to_string_pretty(&key).unwrap_or_default();
    crate::film::write_bytes(&dir.join(REFERENCE_KEY), text.as_bytes())?;
    Ok(Reference {
        film: output.film,
        origin: ReferenceOrigin::Rendered,
        path,
        spp: Some(spp),
        seconds: Some(output.seconds),
    })
}

/// The user's reference EXR (all layers).
pub fn from_file(path: &Path) -> Result<Reference, Error> {
    if !path.is_file() {
        return Err(Error::Usage(format!("--reference {}: no such file", path.display())));
    }
    let film = Film::read_exr(path)?;
    Ok(Reference { film, origin: ReferenceOrigin::File, path: path.to_path_buf(), spp: None, seconds: None })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::Aov;

    #[test]
    fn layers_round_trip_through_exr() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("l.exr");
        let mut film = Film::from_pixels(2, 1, vec![Vec3::new(1.0, 2.0, 3.0), Vec3::splat(0.5)]);
        film.layers.push(("indirect".into(), Aov::Rgb(vec![Vec3::splat(0.25), Vec3::new(0.0, 1.0, 0.0)])));
        film.layers.push(("records".into(), Aov::Scalar(vec![3.0, 4.0])));
        film.write_exr(&path).unwrap();
        let back = Film::read_exr(&path).unwrap();
        assert_eq!(back.pixels, film.pixels);
        assert_eq!(back.rgb_layer("indirect"), film.rgb_layer("indirect"));
        assert_eq!(back.scalar_layer("records"), Some(&[3.0f32, 4.0][..]));
        assert!(back.rgb_layer("direct").is_none());
    }
}
