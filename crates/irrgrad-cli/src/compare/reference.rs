//! The comparison's reference image: the brute-force same-sample integrator at the arms' camera
//! samples (default) or the path tracer, rendered once and cached in the output folder under a
//! key (scene file, scene fingerprint, camera, resolution, integrator, spp, rays, bounces), or
//! an EXR the user gives. A rendered reference also gets its own error estimated
//! ([`SelfError`], from renders with ¼ and 1/16 of its rays or samples), stored with the key.
use super::CompareError as Error;
use glam::Vec3;
use irrgrad::film::Film;
use irrgrad::integrator::brute_force::BruteForceIntegrator;
use irrgrad::integrator::irradiance_cache::world_fingerprint;
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::world::World;
use irrgrad_math::fingerprint::Fnv64;
use irrgrad_math::metrics;
use irrgrad_math::sampler::Sampler;
use irrgrad_math::settings::Choice;
use serde::Serialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// File names of the cached reference inside the output folder.
pub const REFERENCE_EXR: &str = "reference.exr";
pub const REFERENCE_KEY: &str = "reference.json";
/// Bumped when the reference's meaning changes (e.g. its layers), so old caches re-render.
const KEY_VERSION: u32 = 3;

/// Which integrator renders the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase", tag = "integrator")]
pub enum ReferenceKind {
    /// [`BruteForceIntegrator`] with `rays` bounce rays per camera sample, at the arms' samples.
    BruteForce { rays: u32 },
    /// [`PathIntegrator`] with `spp` samples per pixel.
    Path { spp: u32 },
}

impl ReferenceKind {
    pub fn name(self) -> &'static str {
        match self {
            ReferenceKind::BruteForce { .. } => "bruteforce",
            ReferenceKind::Path { .. } => "path",
        }
    }

    /// The same kind with its rays (brute force) or samples (path) divided by `div` (≥ 1).
    fn divided(self, div: u32) -> ReferenceKind {
        match self {
            ReferenceKind::BruteForce { rays } => ReferenceKind::BruteForce { rays: (rays / div).max(1) },
            ReferenceKind::Path { spp } => ReferenceKind::Path { spp: (spp / div).max(1) },
        }
    }

    /// Renders it (AOVs on); `opts.spp` is the arms' camera samples, which the path tracer
    /// replaces with its own.
    fn render(
        self,
        world: &World,
        bounces: u32,
        opts: &RenderOptions,
    ) -> Result<irrgrad::integrator::RenderOutput, Error> {
        let opts = RenderOptions { aov: true, ..opts.clone() };
        Ok(match self {
            ReferenceKind::BruteForce { rays } => {
                BruteForceIntegrator { rays, bounces, batch: 0 }.render(world, &opts)?
            }
            ReferenceKind::Path { spp } => {
                PathIntegrator { max_bounces: bounces }.render(world, &RenderOptions { spp, ..opts })?
            }
        })
    }
}

/// The reference's own error in mean |rel| ([`metrics::ErrorMetrics::mean_abs_rel`]) of the
/// full image and of the indirect buffer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct ReferenceNoise {
    pub full: SelfError,
    pub indirect: Option<SelfError>,
}

/// Where the reference came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceOrigin {
    /// Rendered by this run (and cached for the next).
    Rendered,
    /// Read back from the output folder: its key matched (and, sized to the arms, it was
    /// already precise enough for them).
    Cached,
    /// Sized to the arms: the cached batches, with batches added by this run.
    Extended,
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
    /// How it was rendered (`None` for a user file).
    pub kind: Option<ReferenceKind>,
    /// Its own error (`None` for a user file).
    pub noise: Option<ReferenceNoise>,
}

impl Reference {
    /// The reference's indirect-only buffer, when it has one.
    pub fn indirect(&self) -> Option<&[Vec3]> {
        self.film.rgb_layer("indirect")
    }
}

/// What identifies a rendered reference: if any of it changes, the cache is stale.
pub fn cache_key(scene: &Path, world: &World, kind: ReferenceKind, spp: u32, bounces: u32, sampler: Sampler) -> Value {
    let canonical = scene.canonicalize().unwrap_or_else(|_| scene.to_path_buf());
    let meta = std::fs::metadata(scene).ok();
    let mtime_ns = meta
        .as_ref()
        .and_then(|m| m.modified().ok())
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map(|d| d.as_nanos() as u64);
    let camera = Fnv64::default().str(&world.camera.binding_text()).finish();
    json!({
        "version": KEY_VERSION,
        "scene": canonical.display().to_string(),
        "scene_bytes": meta.map(|m| m.len()),
        "scene_mtime_ns": mtime_ns,
        "scene_fingerprint": format!("{:016x}", world.scene_fingerprint),
        "world_fingerprint": format!("{:016x}", world_fingerprint(world)),
        "camera": format!("{camera:016x}"),
        "resolution": [world.camera.width(), world.camera.height()],
        "integrator": kind.name(),
        "spp": match kind { ReferenceKind::Path { spp } => spp, ReferenceKind::BruteForce { .. } => spp },
        "rays": match kind { ReferenceKind::BruteForce { rays } => Some(rays), ReferenceKind::Path { .. } => None },
        "max_bounces": bounces,
        "sampler": sampler.kind.name(),
        "seed": sampler.seed,
    })
}

/// The cached reference in `dir` if its key equals `key` and its EXR reads back at the right
/// size with an indirect layer, with the noise stored beside the key; `None` means "render it".
fn cached(dir: &Path, key: &Value) -> Option<(Film, ReferenceNoise)> {
    let text = std::fs::read_to_string(dir.join(REFERENCE_KEY)).ok()?;
    let mut stored: Value = serde_json::from_str(&text).ok()?;
    let noise: ReferenceNoise = serde_json::from_value(stored.as_object_mut()?.remove("noise")?).ok()?;
    if &stored != key {
        return None;
    }
    let film = Film::read_exr(&dir.join(REFERENCE_EXR)).ok()?;
    let (w, h) = (key["resolution"][0].as_u64()?, key["resolution"][1].as_u64()?);
    (film.width as u64 == w && film.height as u64 == h && film.rgb_layer("indirect").is_some()).then_some((film, noise))
}

/// The reference of `kind` for `world` (AOVs on, `bounces` diffuse bounces, the arms' `opts`):
/// reused from `dir` when its key matches, else rendered, its noise estimated from two renders
/// with ¼ and 1/16 of its rays or samples, and written with its key (EXR first, key last, so
/// an interrupted write never leaves a key that vouches for a missing image).
pub fn render_or_reuse(
    dir: &Path,
    scene: &Path,
    world: &World,
    kind: ReferenceKind,
    bounces: u32,
    opts: &RenderOptions,
) -> Result<Reference, Error> {
    let key = cache_key(scene, world, kind, opts.spp, bounces, opts.sampler);
    let path = dir.join(REFERENCE_EXR);
    let spp = match kind {
        ReferenceKind::Path { spp } => spp,
        ReferenceKind::BruteForce { .. } => opts.spp,
    };
    if let Some((film, noise)) = cached(dir, &key) {
        return Ok(Reference {
            film,
            origin: ReferenceOrigin::Cached,
            path,
            spp: Some(spp),
            seconds: Some(0.0),
            kind: Some(kind),
            noise: Some(noise),
        });
    }
    let _ = std::fs::remove_file(dir.join(REFERENCE_KEY));
    let output = kind.render(world, bounces, opts)?;
    output.film.write_exr(&path)?;
    let quarter = kind.divided(4).render(world, bounces, opts)?.film;
    let sixteenth = kind.divided(16).render(world, bounces, opts)?.film;
    let noise = noise_of(&output.film, &quarter, &sixteenth);
    let mut stored = key.clone();
    stored["noise"] = serde_json::to_value(noise).unwrap_or(Value::Null);
    let text = serde_json::to_string_pretty(&stored).unwrap_or_default();
    irrgrad::outfile::write_bytes(&dir.join(REFERENCE_KEY), text.as_bytes())?;
    Ok(Reference {
        film: output.film,
        origin: ReferenceOrigin::Rendered,
        path,
        spp: Some(spp),
        seconds: Some(output.seconds),
        kind: Some(kind),
        noise: Some(noise),
    })
}

/// [`ReferenceNoise`] of `full` from renders with ¼ and 1/16 of its rays.
pub fn noise_of(full: &Film, quarter: &Film, sixteenth: &Film) -> ReferenceNoise {
    let mare = |a: &[Vec3], b: &[Vec3]| metrics::compare(a, b, None).mean_abs_rel;
    ReferenceNoise {
        full: self_error(mare(&sixteenth.pixels, &quarter.pixels), mare(&quarter.pixels, &full.pixels)),
        indirect: match (full.rgb_layer("indirect"), quarter.rgb_layer("indirect"), sixteenth.rgb_layer("indirect")) {
            (Some(f), Some(q), Some(s)) => Some(self_error(mare(s, q), mare(q, f))),
            _ => None,
        },
    }
}

/// The user's reference EXR (all layers).
pub fn from_file(path: &Path) -> Result<Reference, Error> {
    if !path.is_file() {
        return Err(Error::Usage(format!("--reference {}: no such file", path.display())));
    }
    let film = Film::read_exr(path)?;
    Ok(Reference {
        film,
        origin: ReferenceOrigin::File,
        path: path.to_path_buf(),
        spp: None,
        seconds: None,
        kind: None,
        noise: None,
    })
}

/// A reference's own error in mean |rel|, and how it was estimated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct SelfError {
    /// The estimated error of the reference itself.
    pub estimate: f64,
    pub from: EstimatedFrom,
}

/// How a reference's own error was estimated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "method")]
pub enum EstimatedFrom {
    /// A fixed-size reference, from two cheaper renders of the same estimator: with a quarter
    /// and a sixteenth of its rays (or samples). If the error falls as N^−p and the three
    /// noises are independent, `d₁ = err(N/16 vs N/4)` and `d₂ = err(N/4 vs N)` satisfy
    /// d₁/d₂ = 4^p and d₂² = e_N² (4^{2p} + 1), so e_N = d₂ / √(r² + 1) with r = d₁/d₂. `r` is
    /// taken at least 2 (p ≥ ½, what plain Monte Carlo gives; stratification gives more), so a
    /// noisy `d₁` never makes the estimate optimistic.
    Fractions {
        /// err(N/16 vs N/4) and err(N/4 vs N).
        sixteenth_vs_quarter: f64,
        quarter_vs_full: f64,
        /// p of error ∝ N^−p, as used (≥ ½).
        exponent: f64,
    },
    /// A reference of independent batches, from the spread between the mean of its even and the
    /// mean of its odd batches ([`super::progressive`]).
    Halves {
        /// err(even batches vs odd batches).
        even_vs_odd: f64,
        batches: u32,
    },
}

impl SelfError {
    /// The estimate of a batched reference: `estimate` from `even_vs_odd` over `batches`.
    pub fn from_halves(estimate: f64, even_vs_odd: f64, batches: u32) -> SelfError {
        SelfError { estimate, from: EstimatedFrom::Halves { even_vs_odd, batches } }
    }

    /// How it was estimated, in words for the report.
    pub fn method(&self) -> String {
        match self.from {
            EstimatedFrom::Fractions { exponent, .. } => {
                format!("estimated from renders with ¼ and 1/16 of its rays: error ∝ N^−{exponent:.2}")
            }
            EstimatedFrom::Halves { batches, .. } => {
                format!("estimated from the spread between its {batches} independent batches, even against odd")
            }
        }
    }
}

/// [`SelfError`] from d₁ = err(N/16 vs N/4) and d₂ = err(N/4 vs N) ([`EstimatedFrom::Fractions`]).
pub fn self_error(sixteenth_vs_quarter: f64, quarter_vs_full: f64) -> SelfError {
    let r = if quarter_vs_full > 0.0 { (sixteenth_vs_quarter / quarter_vs_full).max(2.0) } else { 2.0 };
    SelfError {
        estimate: quarter_vs_full / (r * r + 1.0).sqrt(),
        from: EstimatedFrom::Fractions { sixteenth_vs_quarter, quarter_vs_full, exponent: r.log(4.0) },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irrgrad::film::Aov;

    #[test]
    fn self_error_follows_the_power_law_and_stays_conservative() {
        // e_N = 0.01, p = 1: e_{N/4} = 0.04, e_{N/16} = 0.16.
        let (e1, e4, e16) = (0.01f64, 0.04f64, 0.16f64);
        let exponent = |s: SelfError| match s.from {
            EstimatedFrom::Fractions { exponent, .. } => exponent,
            EstimatedFrom::Halves { .. } => f64::NAN,
        };
        let s = self_error((e16 * e16 + e4 * e4).sqrt(), (e4 * e4 + e1 * e1).sqrt());
        assert!((s.estimate - e1).abs() < 1e-12 && (exponent(s) - 1.0).abs() < 1e-12, "{s:?}");
        // A ratio below 2 (slower than 1/√N) is taken as 2: the estimate never shrinks below
        // d₂/√5.
        let s = self_error(0.05, 0.05);
        assert!((s.estimate - 0.05 / 5f64.sqrt()).abs() < 1e-12 && (exponent(s) - 0.5).abs() < 1e-12);
        assert_eq!(self_error(0.0, 0.0).estimate, 0.0);
    }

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
