//! The reference sized to the arms: rendered in independent batches until its own error,
//! estimated from the spread between its even- and odd-numbered batches, is at most
//! [`super::TRUSTWORTHY_RATIO`] of the best arm's error against it, or [`MAX_BATCHES`] are
//! done (the report then says so).
//!
//! Each batch is an estimate of its own: the brute-force reference's batch `b` draws its bounce
//! rays from a gather domain of its own ([`BruteForceIntegrator::batch`]; batch 0 is exactly the brute-force
//! integrator's image), the path tracer's batch `b` renders with a seed of its own; every batch
//! keeps the arms' camera samples (brute force) or the arms' spp-independent pixel estimate
//! (path tracer). The reference is the mean of the batches, summed in batch order, so it is a
//! pure function of the number of batches, whatever the threads or the runs that rendered them.
//! The sums of the even and odd batches are kept in the output folder beside the reference
//! ([`BATCHES_EXR`]), so a later run whose arms need a finer reference adds batches to it.
use super::reference::{cache_key, Reference, ReferenceKind, ReferenceNoise, ReferenceOrigin, SelfError};
use super::reference::{REFERENCE_EXR, REFERENCE_KEY};
use super::CompareError as Error;
use glam::Vec3;
use irrgrad::film::{Aov, Film};
use irrgrad::integrator::brute_force::BruteForceIntegrator;
use irrgrad::integrator::path::PathIntegrator;
use irrgrad::integrator::{Integrator, RenderOptions};
use irrgrad::world::World;
use irrgrad_math::metrics::EPSILON;
use irrgrad_math::sampler::{hash3, mix64, Sampler};
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// The sums of the even and odd batches, beside [`REFERENCE_EXR`] in the output folder.
pub const BATCHES_EXR: &str = "reference-batches.exr";
/// Batches at most: 16 batches of [`batch_rays`] are 4× the rays of the fixed default.
pub const MAX_BATCHES: u32 = 16;
/// The estimate compares two halves, so at least two batches.
pub const MIN_BATCHES: u32 = 2;
/// Salt of the path tracer's seeds of batches 1, 2, ….
const BATCH_SALT: u64 = 0xba7c_4e50_f2ef;

/// Bounce rays per camera sample of one brute-force batch when `--reference-rays` is not given:
/// a quarter of [`super::default_reference_rays`] (4096 at 1 spp, 256 from 16 spp on). Smaller
/// batches lose more of the stratification of one large set (independent sets of n rays
/// average as n^−½, one set of N converges faster: error ∝ N^−0.8 on the write-up scene), larger
/// ones overshoot the target by more, as the estimate needs two.
pub fn batch_rays(spp: u32) -> u32 {
    super::default_reference_rays(spp) / 4
}

/// Samples per pixel of one path-traced batch when `--reference-spp` is not given.
pub const BATCH_SPP: u32 = super::DEFAULT_REFERENCE_SPP / 4;

/// The path tracer's seed of `batch` (batch 0 keeps the arms' seed).
fn batch_seed(seed: u32, batch: u32) -> u32 {
    if batch == 0 {
        seed
    } else {
        mix64(hash3(seed as u64, batch as u64, BATCH_SALT)) as u32
    }
}

/// Renders batch `batch` of `kind` (one batch's rays or samples), AOVs on, no progress bar.
pub fn render_batch(
    kind: ReferenceKind,
    batch: u32,
    world: &World,
    bounces: u32,
    opts: &RenderOptions,
) -> Result<irrgrad::integrator::RenderOutput, Error> {
    let opts = RenderOptions { aov: true, progress: false, ..opts.clone() };
    Ok(match kind {
        ReferenceKind::BruteForce { rays } => BruteForceIntegrator { rays, bounces, batch }.render(world, &opts)?,
        ReferenceKind::Path { spp } => {
            let sampler = Sampler { seed: batch_seed(opts.sampler.seed, batch), ..opts.sampler };
            PathIntegrator { max_bounces: bounces }.render(world, &RenderOptions { spp, sampler, ..opts })?
        }
    })
}

/// Sums of the image and its direct and indirect layers over some batches.
#[derive(Clone, Debug, PartialEq)]
struct BufferSums {
    image: Vec<Vec3>,
    direct: Vec<Vec3>,
    indirect: Vec<Vec3>,
}

impl BufferSums {
    fn zeros(pixels: usize) -> BufferSums {
        BufferSums {
            image: vec![Vec3::ZERO; pixels],
            direct: vec![Vec3::ZERO; pixels],
            indirect: vec![Vec3::ZERO; pixels],
        }
    }

    fn add(&mut self, film: &Film) {
        let add = |sum: &mut Vec<Vec3>, v: Option<&[Vec3]>| {
            if let Some(v) = v {
                sum.iter_mut().zip(v).for_each(|(s, x)| *s += *x);
            }
        };
        add(&mut self.image, Some(&film.pixels));
        add(&mut self.direct, film.rgb_layer("direct"));
        add(&mut self.indirect, film.rgb_layer("indirect"));
    }
}

/// The batches rendered so far, summed apart by parity (the two independent halves of the
/// estimate).
#[derive(Clone, Debug, PartialEq)]
pub struct BatchSums {
    width: u32,
    height: u32,
    even: BufferSums,
    odd: BufferSums,
    /// Batches summed.
    pub batches: u32,
}

/// Image, direct and indirect of one estimate.
#[derive(Clone, Copy)]
enum Buffer {
    Image,
    Direct,
    Indirect,
}

impl BatchSums {
    pub fn new(width: u32, height: u32) -> BatchSums {
        let n = (width * height) as usize;
        BatchSums { width, height, even: BufferSums::zeros(n), odd: BufferSums::zeros(n), batches: 0 }
    }

    /// Adds the next batch (batch number `self.batches`).
    pub fn add(&mut self, film: &Film) {
        if self.batches % 2 == 0 { &mut self.even } else { &mut self.odd }.add(film);
        self.batches += 1;
    }

    /// Batches in the even and the odd half.
    fn halves(&self) -> (u32, u32) {
        (self.batches.div_ceil(2), self.batches / 2)
    }

    fn buffers(&self, buffer: Buffer) -> (&[Vec3], &[Vec3]) {
        match buffer {
            Buffer::Image => (&self.even.image, &self.odd.image),
            Buffer::Direct => (&self.even.direct, &self.odd.direct),
            Buffer::Indirect => (&self.even.indirect, &self.odd.indirect),
        }
    }

    /// The mean of every batch in `buffer`.
    fn mean(&self, buffer: Buffer) -> Vec<Vec3> {
        let n = self.batches.max(1) as f32;
        let (even, odd) = self.buffers(buffer);
        even.iter().zip(odd).map(|(e, o)| (*e + *o) / n).collect()
    }

    /// The reference: the mean of the batches, with its direct and indirect layers.
    pub fn film(&self) -> Film {
        let mut film = Film::from_pixels(self.width, self.height, self.mean(Buffer::Image));
        film.layers.push(("direct".into(), Aov::Rgb(self.mean(Buffer::Direct))));
        film.layers.push(("indirect".into(), Aov::Rgb(self.mean(Buffer::Indirect))));
        film
    }

    /// The estimated error of the mean in mean |rel| (needs two batches). The halves' means
    /// `A` (nₐ batches) and `B` (n_b) are independent with per-batch variance σ², so A − B has
    /// variance σ²(1/nₐ + 1/n_b) and the mean of all n batches σ²/n: the mean's error is
    /// |A − B| · √((1/n) / (1/nₐ + 1/n_b)) (½ |A − B| for equal halves), taken relative to the
    /// mean as the arms' errors are to the reference.
    fn spread(&self, buffer: Buffer) -> SelfError {
        let (na, nb) = self.halves();
        let (even, odd) = self.buffers(buffer);
        let mut sum = 0.0f64;
        for (e, o) in even.iter().zip(odd) {
            let (a, b) = (*e / na.max(1) as f32, *o / nb.max(1) as f32);
            let mean = (*e + *o) / self.batches.max(1) as f32;
            for c in 0..3 {
                sum += (a[c] as f64 - b[c] as f64).abs() / (mean[c].abs() as f64 + EPSILON as f64);
            }
        }
        let even_vs_odd = sum / (3 * even.len()).max(1) as f64;
        let scale = if nb == 0 {
            f64::INFINITY
        } else {
            let n = self.batches as f64;
            ((1.0 / n) / (1.0 / na as f64 + 1.0 / nb as f64)).sqrt()
        };
        SelfError::from_halves(even_vs_odd * scale, even_vs_odd, self.batches)
    }

    /// The estimated error of the reference, full image and indirect buffer.
    pub fn noise(&self) -> ReferenceNoise {
        ReferenceNoise { full: self.spread(Buffer::Image), indirect: Some(self.spread(Buffer::Indirect)) }
    }

    /// The sums as a film (even image sum, then the other five buffers as layers), for
    /// [`BATCHES_EXR`].
    fn to_film(&self) -> Film {
        let mut film = Film::from_pixels(self.width, self.height, self.even.image.clone());
        for (name, v) in [
            ("even-direct", &self.even.direct),
            ("even-indirect", &self.even.indirect),
            ("odd", &self.odd.image),
            ("odd-direct", &self.odd.direct),
            ("odd-indirect", &self.odd.indirect),
        ] {
            film.layers.push((name.into(), Aov::Rgb(v.clone())));
        }
        film
    }

    /// The sums of `batches` batches back from [`BatchSums::to_film`]'s film.
    fn from_film(film: &Film, batches: u32) -> Option<BatchSums> {
        let layer = |name: &str| film.rgb_layer(name).map(<[Vec3]>::to_vec);
        Some(BatchSums {
            width: film.width,
            height: film.height,
            even: BufferSums {
                image: film.pixels.clone(),
                direct: layer("even-direct")?,
                indirect: layer("even-indirect")?,
            },
            odd: BufferSums { image: layer("odd")?, direct: layer("odd-direct")?, indirect: layer("odd-indirect")? },
            batches,
        })
    }
}

/// The best arm's error against a candidate reference, on the buffer the comparison grades.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BestArm {
    /// True when graded on the indirect buffer, else on the full image.
    pub indirect: bool,
    /// Its mean |rel|.
    pub error: f64,
}

/// One check of the stopping rule: after `batches` batches, the reference's estimated error
/// and the target (a tenth of the best arm's error against that reference).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BatchStep {
    pub batches: u32,
    pub estimate: f64,
    pub target: f64,
}

/// How the reference was sized.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sizing {
    /// Rays (brute force) or samples (path) of one batch.
    pub batch: ReferenceKind,
    /// Batches in the reference, and of them those this run rendered.
    pub batches: u32,
    pub rendered_batches: u32,
    /// Whether the cap ([`BatchPlan::cap`]) stopped it before its error reached the target.
    pub capped: bool,
    pub cap: u32,
    /// Every check of the stopping rule this run made, in order.
    pub steps: Vec<BatchStep>,
}

/// The key of a batched reference: [`cache_key`] of one batch, marked as batched.
fn batched_key(scene: &Path, world: &World, batch: ReferenceKind, bounces: u32, opts: &RenderOptions) -> Value {
    let mut key = cache_key(scene, world, batch, opts.spp, bounces, opts.sampler);
    key["batched"] = Value::Bool(true);
    key
}

/// The batches cached in `dir` under `key` (`None`: start from none).
fn cached_sums(dir: &Path, key: &Value, (width, height): (u32, u32)) -> Option<BatchSums> {
    let text = std::fs::read_to_string(dir.join(REFERENCE_KEY)).ok()?;
    let mut stored: Value = serde_json::from_str(&text).ok()?;
    let object = stored.as_object_mut()?;
    object.remove("noise");
    let batches = u32::try_from(object.remove("batches")?.as_u64()?).ok()?;
    if &stored != key || batches == 0 {
        return None;
    }
    let film = Film::read_exr(&dir.join(BATCHES_EXR)).ok()?;
    let sums = BatchSums::from_film(&film, batches)?;
    (sums.width == width && sums.height == height).then_some(sums)
}

/// Writes the reference, its batch sums and its key (the key last, after removing the old one,
/// so an interrupted write never leaves a key that vouches for missing or other images).
fn store(dir: &Path, key: &Value, sums: &BatchSums, film: &Film) -> Result<(), Error> {
    let _ = std::fs::remove_file(dir.join(REFERENCE_KEY));
    film.write_exr(&dir.join(REFERENCE_EXR))?;
    sums.to_film().write_exr(&dir.join(BATCHES_EXR))?;
    let mut stored = key.clone();
    stored["batches"] = sums.batches.into();
    stored["noise"] = serde_json::to_value(sums.noise()).unwrap_or(Value::Null);
    let text = serde_json::to_string_pretty(&stored).unwrap_or_default();
    irrgrad::outfile::write_bytes(&dir.join(REFERENCE_KEY), text.as_bytes())?;
    Ok(())
}

/// The progress bar of the batches: the estimated error against the target. Hidden as the
/// renderer's bars are: when not asked for, when stderr is not a terminal, and under CI.
fn batch_bar(enabled: bool, cap: u32) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() || std::env::var_os("CI").is_some() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(cap as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("reference [{bar:32}] {pos}/{len} batches {elapsed_precise} {msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    bar
}

/// What a reference sized to the arms is made of and when it stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatchPlan {
    /// One batch: its rays (brute force) or samples per pixel (path tracer).
    pub batch: ReferenceKind,
    /// Diffuse bounces, as the cache's.
    pub bounces: u32,
    /// The target: the reference's estimated error at most `ratio` × the best arm's.
    pub ratio: f64,
    /// Batches at most ([`MAX_BATCHES`] for `compare`).
    pub cap: u32,
}

/// The reference of `plan`'s batches for `world` (the scene file `scene`, the arms' `opts`),
/// sized to the arms: the batches cached in `dir` under the same key are taken first, then
/// batches are added until the estimated error on the buffer `best` grades is at most
/// `plan.ratio` × the best arm's error against the reference so far (`best` returns `None` when
/// no arm has a finite error: then two batches), or `plan.cap` batches are done. A cached
/// reference that already meets the target is reused as it is.
pub fn sized_to_arms(
    dir: &Path,
    scene: &Path,
    world: &World,
    plan: BatchPlan,
    opts: &RenderOptions,
    best: &dyn Fn(&Film) -> Option<BestArm>,
) -> Result<(Reference, Sizing), Error> {
    let BatchPlan { batch, bounces, ratio, cap } = plan;
    let key = batched_key(scene, world, batch, bounces, opts);
    let size = (world.camera.width(), world.camera.height());
    let mut sums = cached_sums(dir, &key, size).unwrap_or_else(|| BatchSums::new(size.0, size.1));
    let cached_batches = sums.batches;
    let bar = batch_bar(opts.progress, cap);
    bar.set_position(sums.batches as u64);
    let (mut steps, mut seconds, mut capped) = (Vec::new(), 0.0, false);
    loop {
        if sums.batches >= MIN_BATCHES {
            let film = sums.film();
            let noise = sums.noise();
            let step = match best(&film) {
                Some(b) => {
                    let own = if b.indirect { noise.indirect.unwrap_or(noise.full) } else { noise.full };
                    BatchStep { batches: sums.batches, estimate: own.estimate, target: ratio * b.error }
                }
                None => BatchStep { batches: sums.batches, estimate: noise.full.estimate, target: f64::INFINITY },
            };
            steps.push(step);
            bar.set_message(format!("error {:.4} → target {:.4}", step.estimate, step.target));
            if step.estimate <= step.target {
                break;
            }
            if sums.batches >= cap.max(MIN_BATCHES) {
                capped = true;
                break;
            }
        }
        let output = render_batch(batch, sums.batches, world, bounces, opts)?;
        seconds += output.seconds;
        sums.add(&output.film);
        store(dir, &key, &sums, &sums.film())?;
        bar.set_position(sums.batches as u64);
    }
    bar.finish_and_clear();
    let rendered_batches = sums.batches - cached_batches;
    let film = sums.film();
    if rendered_batches == 0 && !dir.join(REFERENCE_EXR).is_file() {
        film.write_exr(&dir.join(REFERENCE_EXR))?; // the sums are the reference; its EXR was removed
    }
    let origin = match (cached_batches, rendered_batches) {
        (0, _) => ReferenceOrigin::Rendered,
        (_, 0) => ReferenceOrigin::Cached,
        _ => ReferenceOrigin::Extended,
    };
    let total = match batch {
        ReferenceKind::BruteForce { rays } => ReferenceKind::BruteForce { rays: rays * sums.batches },
        ReferenceKind::Path { spp } => ReferenceKind::Path { spp: spp * sums.batches },
    };
    let reference = Reference {
        film,
        origin,
        path: dir.join(REFERENCE_EXR),
        spp: Some(match total {
            ReferenceKind::Path { spp } => spp,
            ReferenceKind::BruteForce { .. } => opts.spp,
        }),
        seconds: Some(seconds),
        kind: Some(total),
        noise: Some(sums.noise()),
    };
    Ok((reference, Sizing { batch, batches: sums.batches, rendered_batches, capped, cap, steps }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn film(v: f32) -> Film {
        let mut f = Film::from_pixels(2, 1, vec![Vec3::splat(v); 2]);
        f.layers.push(("direct".into(), Aov::Rgb(vec![Vec3::splat(0.5 * v); 2])));
        f.layers.push(("indirect".into(), Aov::Rgb(vec![Vec3::splat(0.5 * v); 2])));
        f
    }

    #[test]
    fn halves_give_the_mean_and_its_spread() {
        let mut sums = BatchSums::new(2, 1);
        for v in [1.0, 3.0] {
            sums.add(&film(v));
        }
        assert_eq!(sums.film().pixels, vec![Vec3::splat(2.0); 2]);
        assert_eq!(sums.film().rgb_layer("indirect").unwrap(), &[Vec3::splat(1.0); 2]);
        // Two batches: ½ |1 − 3| / (2 + ε).
        let e = sums.noise().full.estimate;
        assert!((e - 1.0 / (2.0 + EPSILON as f64)).abs() < 1e-6, "{e}");
        // Three batches 1, 3, 2: A = 1.5 (2 batches), B = 3; √((1/3) / (1/2 + 1)) = √(2/9).
        sums.add(&film(2.0));
        let e = sums.noise().full.estimate;
        let expected = 1.5 / (2.0 + EPSILON as f64) * (2.0f64 / 9.0).sqrt();
        assert!((e - expected).abs() < 1e-6, "{e} vs {expected}");
        // One batch has no estimate: infinitely uncertain.
        let mut one = BatchSums::new(2, 1);
        one.add(&film(1.0));
        assert!(one.noise().full.estimate.is_infinite());
    }

    #[test]
    fn sums_round_trip_through_their_film() {
        let mut sums = BatchSums::new(2, 1);
        for v in [1.0, 3.0, 0.25] {
            sums.add(&film(v));
        }
        assert_eq!(BatchSums::from_film(&sums.to_film(), 3), Some(sums));
    }

    #[test]
    fn batch_zero_keeps_the_arms_seed() {
        assert_eq!(batch_seed(7, 0), 7);
        assert_ne!(batch_seed(7, 1), batch_seed(7, 2));
    }
}
