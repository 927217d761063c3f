//! Random numbers that are a pure function of their logical indices (domain, sample,
//! dimension), so images do not depend on thread count or scheduling.
//!
//! One abstraction, [`Stream`]: the numbers of one logical sample (a camera sample of a pixel,
//! a stratum of a record's gather, a bounce ray of the brute-force reference). It is made by a
//! [`Sampler`] — the `sampler` and `seed` settings — from a *domain* (pixel index, gather key)
//! and a *sample index*; each call advances the *dimension*. Two kinds:
//!
//! - `independent`: every number is a counter-based hash of (domain, sample, dimension); only
//!   [`Stream::stratified2`] stratifies (a jittered grid, or N-rooks when the count is not a
//!   square) — the sampler every image was made with before the Sobol sampler, kept for comparison.
//! - `sobol`: Owen-scrambled Sobol points (Sobol 1967; Owen 1998) from the `sobol_burley` crate
//!   (Burley 2020, "Practical Hash-based Owen Scrambling"), *padded* as in pbrt-v4's
//!   `PaddedSobolSampler` (pbrt-v4 book §8.7): every dimension pair is Sobol's first two
//!   dimensions — a (0,2)-sequence, the best 2-D stratification there is — with its own Owen
//!   scramble and sample-index shuffle, seeded by a hash of (domain, dimension). The samples of
//!   one domain are stratified within each pair, and pairs are randomly decorrelated from one
//!   another (Burley §4). Any power-of-two prefix of a pixel's samples is a (0,m,2)-net in every
//!   pair; other counts use a prefix of the shuffled sequence (still unbiased, slightly less even).
//!
//! The dimension layout (pairs are consumed in this fixed order; a 1-D draw takes one dimension,
//! a pair two, and a draw whose value is not needed — a point or spot light's point, the
//! environment ray without an environment, the last vertex's bounce — still takes its
//! dimensions ([`Stream::skip`]), so later vertices keep theirs):
//!
//! | dimensions | what |
//! |---|---|
//! | camera stream 0–1 | sub-pixel position ([`Stream::stratified2`]; the path tracer's: [`Stream::pixel2`]); a thin lens's point is a side pair ([`Stream::side2`], slot 0), outside this layout, so a pinhole's samples keep their numbers |
//! | per path vertex, ≤ 8 lights | one pair per light: point on the light (in light order) |
//! | per path vertex, > 8 lights | one 1-D draw (light choice), one pair (point on it; its first coordinate the choice's rescaled draw, but for power); at a camera hit under the exhaustive sampler or the BVH one more pair, a [`Stream::set2`] of two (the two choices where the importance is spread) |
//! | per path vertex, then | one pair: environment ray; one pair: diffuse bounce direction (the path tracer's camera vertex: [`Stream::joint2`]) |
//! | gather stream 0–1 (domain: record key, sample: stratum) | jitter inside the M×N stratum |
//! | brute-force stream 0–1 (domain: camera sample, sample: ray) | point of the √N×√N bounce set |
//! | after the first pair of a gather / brute-force stream | the path vertex layout again |
//!
//! **The path tracer's camera pair and first bounce are one 4-D point.** Padding
//! pairs the sub-pixel position and the bounce direction at random, so the part of the integrand
//! that depends on both — which surface a sample at an edge pixel sees decides what its bounce
//! integrates — converges only as O(n^-1): the samples landing on one side of the edge take a
//! random subset of the bounce net. Under Sobol the path tracer therefore draws the bounce
//! direction of the camera vertex as Sobol dimensions 0–1 and the sub-pixel position as
//! dimensions 2–3 of one Owen-scrambled 4-D Sobol point (one index shuffle, each coordinate its
//! own scramble; Burley 2020 §4's 4-D sets): the bounce keeps the (0,2)-sequence (its pair
//! carries most of the error: pixels lit only by the bounce), the pixel pair is a (1,m,2)-net
//! for m = 6…10 and the four together a (t,m,4)-net with t ≤ 3 instead of no joint structure.
//! (Sobol dimensions 2–3 for the bounce, as a global Sobol sampler would take them, measured
//! worse: docs/irradiance-caching.md §4.7.) Every other pair stays padded.
//!
//! Under Sobol, cosine-weighted bounce directions use the concentric map (Shirley & Chiu 1997,
//! "A Low Distortion Map Between Disk and Square"), which keeps strata compact where the polar
//! map makes thin wedges near the normal; the independent sampler keeps the polar map (for
//! independent numbers every area-preserving map gives the same statistics, and its images stay
//! bit-identical).
//!
//! Sobol covers the first `SOBOL_DIMENSIONS` dimensions of a stream and the first 2¹⁶
//! samples of a domain (`sobol_burley`'s limit); beyond either, a stream falls back to the
//! hash numbers, which are equally unbiased. Deep vertices gain little from stratification (the
//! integrand's effective dimension is high there), so the bound costs nothing measurable.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use crate::declare_settings;
use crate::settings::{Choice, Kind, Spec};
use glam::{Vec2, Vec3};

pub use crate::warp::{concentric_cosine_hemisphere, cosine_hemisphere, uniform_sphere, uniform_triangle, Frame};

/// Dimensions of a stream that Sobol covers (the camera pair plus three vertices of a scene
/// with at most eight lights); later dimensions use the hash numbers.
const SOBOL_DIMENSIONS: u64 = 64;

/// Samples of one domain that Sobol covers (`sobol_burley` supports 2¹⁶); later samples use the
/// hash numbers.
const SOBOL_SAMPLES: u64 = 1 << 16;

/// Salt of the per-(domain, dimension) Sobol scrambling seeds.
const SOBOL_SALT: u64 = 0x50b0_15c7_a3b1_e5d1;
/// Where the pairs of [`Stream::side2`] sit: far past any dimension a path reaches.
const SIDE_DIMENSIONS: u64 = 1 << 40;

/// Salt of the index shuffle shared by the two pairs of the path tracer's 4-D point
/// ([`Stream::pixel2`], [`Stream::joint2`]).
const SOBOL_4D_SALT: u64 = 0x4d50_1a7e_6b0c_93f5;

/// SplitMix64's finaliser: a bijective 64-bit mix with good avalanche.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// Hashes a tuple of logical indices to 64 random bits.
#[inline]
pub fn hash3(a: u64, b: u64, c: u64) -> u64 {
    hash3_tail(hash3_head(a), b, c)
}

/// The part of [`hash3`] that depends on its first index alone (computed once where many
/// hashes share it).
#[inline]
fn hash3_head(a: u64) -> u64 {
    mix64(a ^ 0x9e3779b97f4a7c15)
}

/// [`hash3`] of (a, b, c) from `head` = [`hash3_head`]`(a)`.
#[inline]
fn hash3_tail(head: u64, b: u64, c: u64) -> u64 {
    mix64(mix64(head.wrapping_add(b)).wrapping_add(c))
}

/// A uniform float in [0, 1) from 64 random bits (24 bits of mantissa).
#[inline]
pub fn to_unit(bits: u64) -> f32 {
    (bits >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// Which numbers a [`Stream`] returns (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplerKind {
    /// Owen-scrambled, padded Sobol points.
    Sobol,
    /// Independent hash numbers (a jittered grid for the pixel position).
    Independent,
}

impl Choice for SamplerKind {
    const NAMES: &'static [&'static str] = &["sobol", "independent"];
    const VARIANTS: &'static [Self] = &[SamplerKind::Sobol, SamplerKind::Independent];
}

declare_settings! {
    /// How every random number of a render is drawn: the sampler kind and a seed.
    pub struct Sampler {
        /// Sobol or independent numbers (module doc).
        kind: SamplerKind = Spec {
            name: "sampler", scene_keys: &["sampler"], kind: Kind::Choice(SamplerKind::NAMES),
            default: "sobol", value_name: "KIND",
            help: "Random numbers: owen-scrambled sobol, or independent hashes (the comparison arm)",
            binds_cache: false,
        },
        /// Decorrelates renders of the same scene (e.g. an image from its reference); 0 is the
        /// numbers every earlier image used.
        seed: u32 = Spec {
            name: "seed", scene_keys: &["seed"], kind: Kind::Count { min: 0, max: u32::MAX as u64 },
            default: "0", value_name: "N", help: "Seed of every random number (0 = the recorded images)",
            binds_cache: false,
        },
    }
}

impl Copy for Sampler {}

impl Sampler {
    /// A sampler of `kind` with seed 0.
    pub fn of(kind: SamplerKind) -> Sampler {
        Sampler { kind, seed: 0 }
    }
    /// The stream of sample `sample` of `domain` (a pixel index, a gather key, ...).
    pub fn stream(&self, domain: u64, sample: u64) -> Stream {
        let (key, salt) = self.key_of(domain);
        Stream { key, salt, sample, dimension: 0, kind: self.kind }
    }

    /// The streams of every sample of `domain` ([`DomainStreams`]).
    pub fn domain(&self, domain: u64) -> DomainStreams {
        let (key, salt) = self.key_of(domain);
        // Sobol covers the first pair of every stream (its sample permitting).
        let first_pair = if self.kind == SamplerKind::Sobol {
            let seed = hash3(key, 0, SOBOL_SALT);
            FirstPair::Sobol { shuffle: seed as u32, scramble: mix64(seed) }
        } else {
            FirstPair::Hashed
        };
        DomainStreams { key, salt, kind: self.kind, head: hash3_head(key), first_pair }
    }

    /// The key of `domain`'s streams and the seed's salt.
    #[inline]
    fn key_of(&self, domain: u64) -> (u64, u64) {
        // mix64(0) = 0: seed 0 leaves the keys, and so the images, as they were.
        let salt = mix64((self.seed as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        (mix64(domain) ^ salt, salt)
    }
}

/// The streams of one domain, with what their first pairs share hashed once: a record's
/// gather draws each stratum's jitter, the first pair of the stratum's stream, from one of
/// these ([`DomainStreams::first_pair`]). The numbers are exactly [`Sampler::stream`]'s.
#[derive(Clone, Copy, Debug)]
pub struct DomainStreams {
    key: u64,
    salt: u64,
    kind: SamplerKind,
    /// [`hash3_head`] of `key`: the hash numbers' shared part.
    head: u64,
    first_pair: FirstPair,
}

/// The hash numbers of dimensions `dimension`, `dimension + 1` of `sample` in the domain whose
/// key has [`hash3_head`] `head`: two [`Stream::next`]s out of Sobol's range, their shared
/// part of the hash computed once.
#[inline]
fn hashed_pair(head: u64, sample: u64, dimension: u64) -> Vec2 {
    let h = mix64(head.wrapping_add(sample));
    Vec2::new(to_unit(mix64(h.wrapping_add(dimension))), to_unit(mix64(h.wrapping_add(dimension + 1))))
}

/// How the first pair of a domain's streams is drawn.
#[derive(Clone, Copy, Debug)]
enum FirstPair {
    /// Sobol dimensions 0–1 under the pair's shuffle and scramble (samples Sobol covers).
    Sobol { shuffle: u32, scramble: u64 },
    /// Hash numbers (the independent sampler).
    Hashed,
}

impl DomainStreams {
    /// Sample `sample`'s stream: [`Sampler::stream`] of this domain.
    #[inline]
    pub fn stream(&self, sample: u64) -> Stream {
        Stream { key: self.key, salt: self.salt, sample, dimension: 0, kind: self.kind }
    }

    /// Sample `sample`'s first pair and its stream after it: the same as [`Self::stream`]
    /// followed by [`Stream::next2`].
    #[inline]
    pub fn first_pair(&self, sample: u64) -> (Vec2, Stream) {
        let stream = Stream { dimension: 2, ..self.stream(sample) };
        let u = match self.first_pair {
            FirstPair::Sobol { shuffle, scramble } if sample < SOBOL_SAMPLES => {
                Vec2::from_array(owen_sobol_pair(sample as u32, shuffle, scramble, 0))
            }
            FirstPair::Sobol { .. } | FirstPair::Hashed => hashed_pair(self.head, sample, 0),
        };
        (u, stream)
    }
}

/// The numbers of one logical sample: `(domain, sample)` name it, and each call advances the
/// dimension. Domains keep unrelated uses apart (pixel index, record key, ...).
#[derive(Clone, Copy, Debug)]
pub struct Stream {
    key: u64,
    /// The seed's contribution to `key`, passed on to [`Stream::fork`]ed streams.
    salt: u64,
    sample: u64,
    dimension: u64,
    kind: SamplerKind,
}

impl Stream {
    /// An independent stream with seed 0 (tests, benchmarks, studies).
    pub fn new(domain: u64, sample: u64) -> Stream {
        Sampler::of(SamplerKind::Independent).stream(domain, sample)
    }
    /// A stream of another domain with this stream's kind and seed (a sub-task with its own
    /// sample indices, e.g. the brute-force reference's bounce rays).
    pub fn fork(&self, domain: u64, sample: u64) -> Stream {
        Stream { key: mix64(domain) ^ self.salt, sample, dimension: 0, ..*self }
    }
    /// A stream derived from this one for a sub-task (e.g. one gather stratum).
    pub fn child(&self, index: u64) -> Stream {
        let key = hash3(self.key, self.sample, self.dimension ^ 0xa5a5_0000_0000);
        Stream { key, sample: index, dimension: 0, ..*self }
    }
    pub fn kind(&self) -> SamplerKind {
        self.kind
    }

    /// The 64 random bits that scramble dimensions `dimension..dimension + count`, when Sobol
    /// covers them.
    #[inline]
    fn sobol_seed(&self, count: u64) -> Option<u64> {
        let covered = self.kind == SamplerKind::Sobol
            && self.dimension + count <= SOBOL_DIMENSIONS
            && self.sample < SOBOL_SAMPLES;
        covered.then(|| hash3(self.key, self.dimension, SOBOL_SALT))
    }

    #[inline]
    fn hashed(&mut self) -> f32 {
        let u = to_unit(hash3(self.key, self.sample, self.dimension));
        self.dimension += 1;
        u
    }

    /// The next uniform number in [0, 1). (A stream is endless, so it is not an `Iterator`.)
    #[allow(clippy::should_implement_trait)]
    #[inline]
    pub fn next(&mut self) -> f32 {
        match self.sobol_seed(1) {
            Some(seed) => {
                self.dimension += 1;
                owen_sobol(self.sample as u32, seed)[0]
            }
            None => self.hashed(),
        }
    }

    /// Advances past `count` dimensions whose numbers are not needed (a delta light's point, the
    /// environment ray of a scene without one): the same layout as drawing them, without the cost.
    #[inline]
    pub fn skip(&mut self, count: u64) {
        self.dimension += count;
    }

    /// The next uniform point in [0, 1)²: two dimensions, stratified together under Sobol.
    #[inline]
    pub fn next2(&mut self) -> Vec2 {
        match self.sobol_seed(2) {
            Some(seed) => {
                self.dimension += 2;
                Vec2::from_array(owen_sobol(self.sample as u32, seed))
            }
            None => {
                let u = hashed_pair(hash3_head(self.key), self.sample, self.dimension);
                self.dimension += 2;
                u
            }
        }
    }

    /// A pair beside the stream's dimensions, which it does not advance: for numbers only some
    /// scenes draw (a camera lens), so that the others keep their layout. `slot` names the pair.
    /// Under Sobol an Owen-scrambled Sobol pair of its own over the stream's samples (over a
    /// pixel's samples a (0,2)-sequence), otherwise hash numbers.
    pub fn side2(&self, slot: u64) -> Vec2 {
        let dimension = SIDE_DIMENSIONS + 2 * slot;
        if self.kind == SamplerKind::Sobol && self.sample < SOBOL_SAMPLES {
            Vec2::from_array(owen_sobol(self.sample as u32, hash3(self.key, dimension, SOBOL_SALT)))
        } else {
            hashed_pair(hash3_head(self.key), self.sample, dimension)
        }
    }

    /// The next pair of dimensions as a set of `count` points stratified over [0, 1)² for this
    /// sample (an area light's `nsamples` points): under Sobol, points sample·count … + count − 1
    /// of the pair's sequence, so a power-of-two set is a (0,m,2)-net and the sets of a pixel's
    /// samples together are a prefix of one (0,2)-sequence; otherwise a jittered grid (square
    /// counts) or N-rooks of hash numbers. Takes two dimensions, as [`Stream::next2`] does.
    pub fn set2(&mut self, count: u32) -> PointSet {
        let first = self.sample.saturating_mul(count as u64);
        let covered = self.kind == SamplerKind::Sobol
            && self.dimension + 2 <= SOBOL_DIMENSIONS
            && first + count as u64 <= SOBOL_SAMPLES;
        let sobol = covered.then(|| hash3(self.key, self.dimension, SOBOL_SALT));
        let set = PointSet { key: self.key, first, dimension: self.dimension, count, sobol };
        self.dimension += 2;
        set
    }

    /// The index shuffle of this sample's 4-D Sobol point, and whether Sobol covers a pair at
    /// the current dimension.
    #[inline]
    fn sobol4_shuffle(&self) -> Option<u32> {
        let covered =
            self.kind == SamplerKind::Sobol && self.dimension + 2 <= SOBOL_DIMENSIONS && self.sample < SOBOL_SAMPLES;
        covered.then(|| hash3(self.key, 0, SOBOL_4D_SALT) as u32)
    }

    /// The path tracer's sub-pixel position (module doc): under Sobol, dimensions 2–3 of the
    /// 4-D point whose dimensions 0–1 are the camera vertex's bounce ([`Stream::joint2`]);
    /// otherwise exactly [`Stream::stratified2`]. Takes two dimensions.
    pub fn pixel2(&mut self, count: u32, seed: u32) -> Vec2 {
        match self.sobol4_shuffle() {
            Some(shuffle) => {
                let scramble = mix64(hash3(self.key, self.dimension, SOBOL_SALT));
                self.dimension += 2;
                Vec2::from_array(owen_sobol_pair(self.sample as u32, shuffle, scramble, 2))
            }
            None => self.stratified2(count, seed),
        }
    }

    /// The pair that completes this sample's 4-D point with [`Stream::pixel2`] (the path
    /// tracer's first bounce): under Sobol, Sobol dimensions 0–1 under the same index shuffle,
    /// with scrambles of their own — over a pixel's samples a (0,2)-sequence like every padded
    /// pair, and stratified jointly with the sub-pixel position; otherwise exactly
    /// [`Stream::next2`]. Takes two dimensions.
    pub fn joint2(&mut self) -> Vec2 {
        match self.sobol4_shuffle() {
            Some(shuffle) => {
                let scramble = mix64(hash3(self.key, self.dimension, SOBOL_SALT));
                self.dimension += 2;
                Vec2::from_array(owen_sobol_pair(self.sample as u32, shuffle, scramble, 0))
            }
            None => self.next2(),
        }
    }

    /// A cosine-weighted direction around +z (pdf = cos θ / π) from `u`, with this stream's map:
    /// concentric under Sobol, polar for independent numbers (module doc).
    #[inline]
    pub fn cosine_hemisphere(&self, u: Vec2) -> Vec3 {
        match self.kind {
            SamplerKind::Sobol => concentric_cosine_hemisphere(u),
            SamplerKind::Independent => cosine_hemisphere(u),
        }
    }

    /// This sample's point of a set of `count` stratified over [0, 1)² (the sample index is the
    /// point's index): under Sobol the next pair (the set is a (0,2)-sequence prefix); otherwise
    /// a jittered grid when `count` is a square, else N-rooks (one point per row and column
    /// stratum, columns permuted by `seed`).
    pub fn stratified2(&mut self, count: u32, seed: u32) -> Vec2 {
        let jitter = self.next2();
        if self.kind == SamplerKind::Sobol {
            // Out of Sobol's range `jitter` is a hash point: uniform over the square, so unbiased.
            return jitter;
        }
        let index = self.sample as u32;
        let side = (count as f32).sqrt().round() as u32;
        if side * side == count {
            let (sx, sy) = (index % side, index / side);
            Vec2::new((sx as f32 + jitter.x) / side as f32, (sy as f32 + jitter.y) / side as f32)
        } else {
            let column = permute(index, count, seed);
            Vec2::new((index as f32 + jitter.x) / count as f32, (column as f32 + jitter.y) / count as f32)
        }
    }
}

/// A set of `count` points stratified over [0, 1)² for one logical sample, taken from one pair
/// of dimensions ([`Stream::set2`]). Point `j` is a pure function of (domain, sample,
/// dimension, j).
#[derive(Clone, Copy, Debug)]
pub struct PointSet {
    key: u64,
    /// Index of the set's first point in the pair's sequence: sample · count.
    first: u64,
    dimension: u64,
    count: u32,
    /// The pair's Sobol scramble, when Sobol covers the set.
    sobol: Option<u64>,
}

impl PointSet {
    pub fn len(&self) -> u32 {
        self.count
    }
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// Point `j` (< `count`) of the set.
    pub fn point(&self, j: u32) -> Vec2 {
        let index = self.first + j as u64;
        if let Some(seed) = self.sobol {
            return Vec2::from_array(owen_sobol(index as u32, seed));
        }
        let jitter = Vec2::new(
            to_unit(hash3(self.key, index, self.dimension)),
            to_unit(hash3(self.key, index, self.dimension + 1)),
        );
        let n = self.count;
        let side = (n as f32).sqrt().round() as u32;
        if side * side == n {
            let (sx, sy) = (j % side, j / side);
            Vec2::new((sx as f32 + jitter.x) / side as f32, (sy as f32 + jitter.y) / side as f32)
        } else {
            let seed = hash3(self.key, self.first, self.dimension ^ 0x5e7) as u32;
            let column = permute(j, n, seed);
            Vec2::new((j as f32 + jitter.x) / n as f32, (column as f32 + jitter.y) / n as f32)
        }
    }
}

/// Point `index` of Sobol's first two dimensions, shuffled and Owen-scrambled by `seed`
/// (Burley 2020 §3–4): the index is nested-uniform scrambled (a random order that keeps every
/// power-of-two prefix a (0,m,2)-net), then each coordinate gets its own hash-based Owen
/// scramble. The pair shares one shuffle, so it stays a 2-D net.
#[inline]
fn owen_sobol(index: u32, seed: u64) -> [f32; 2] {
    owen_sobol_pair(index, seed as u32, mix64(seed), 0)
}

/// Sobol dimensions `first`, `first + 1` of point `index`, the index nested-uniform shuffled by
/// `shuffle` and each coordinate Owen-scrambled by one half of `scramble` (Burley 2020 §3–4).
/// Pairs drawn with one `shuffle` are coordinates of one multi-dimensional Sobol point.
#[inline]
fn owen_sobol_pair(index: u32, shuffle: u32, scramble: u64, first: u32) -> [f32; 2] {
    use sobol_burley::parts::{owen_scramble_rev, u32_to_f32_norm};
    let index_rev = owen_scramble_rev(index.reverse_bits(), shuffle);
    let [x, y] = sobol_pair_rev(index_rev, first);
    let coordinate = |sobol_rev: u32, bits: u32| u32_to_f32_norm(owen_scramble_rev(sobol_rev, bits).reverse_bits());
    [coordinate(x, scramble as u32), coordinate(y, (scramble >> 32) as u32)]
}

/// The pairs of Sobol dimensions the samplers draw: (0, 1) for every padded pair, (2, 3) for
/// the path tracer's sub-pixel position ([`Stream::pixel2`]).
const SOBOL_PAIRS: usize = 2;

/// `sobol_burley::parts::sobol_rev` of dimensions `first`, `first + 1` (`first` 0 or 2) by
/// table: a Sobol point is the XOR of its dimension's direction vectors over the index's set
/// bits, and the crate reads the top 16 bits of the reversed index, so two 256-entry tables per
/// pair (one per byte) give exactly the crate's bits, two loads instead of a loop over the bits.
#[inline]
fn sobol_pair_rev(index_rev: u32, first: u32) -> [u32; 2] {
    let tables = &SOBOL_PAIR_TABLES[(first / 2) as usize];
    let (high, low) = (&tables[0][(index_rev >> 24) as usize], &tables[1][((index_rev >> 16) & 255) as usize]);
    [high[0] ^ low[0], high[1] ^ low[1]]
}

/// Per pair of dimensions, the crate's `sobol_rev` of every value of the reversed index's top
/// byte and of its second byte ([`sobol_pair_rev`]).
type SobolPairTables = [[[[u32; 2]; 256]; 2]; SOBOL_PAIRS];

static SOBOL_PAIR_TABLES: std::sync::LazyLock<Box<SobolPairTables>> = std::sync::LazyLock::new(|| {
    use sobol_burley::parts::sobol_rev;
    let mut tables = Box::new([[[[0; 2]; 256]; 2]; SOBOL_PAIRS]);
    for (pair, table) in tables.iter_mut().enumerate() {
        let dimension = 2 * pair as u32;
        for byte in 0..256u32 {
            for (half, shift) in [(0, 24), (1, 16)] {
                let bits = byte << shift;
                table[half][byte as usize] = [sobol_rev(bits, dimension), sobol_rev(bits, dimension + 1)];
            }
        }
    }
    tables
});

/// Kensler's hash-based permutation of [0, n): element `i` of permutation `seed`.
pub fn permute(mut i: u32, n: u32, seed: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= seed;
        i = i.wrapping_mul(0xe170893d);
        i ^= seed >> 16;
        i ^= (i & w) >> 4;
        i ^= seed >> 8;
        i = i.wrapping_mul(0x0929eb3f);
        i ^= seed >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | seed >> 27);
        i = i.wrapping_mul(0x6935fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dcb303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e501cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return (i.wrapping_add(seed)) % n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    #[test]
    fn sobol_tables_match_the_crate() {
        use sobol_burley::parts::sobol_rev;
        for i in 0..20_000u32 {
            let index_rev = crate::sampler::mix64(i as u64) as u32;
            for first in [0, 2] {
                let expected = [sobol_rev(index_rev, first), sobol_rev(index_rev, first + 1)];
                assert_eq!(sobol_pair_rev(index_rev, first), expected, "index {index_rev:#x}, dimension {first}");
            }
        }
    }

    #[test]
    fn permute_is_a_permutation() {
        for n in [1u32, 2, 3, 7, 16, 100] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let p = permute(i, n, 1234) as usize;
                assert!(!seen[p], "duplicate {p} for n={n}");
                seen[p] = true;
            }
        }
    }

    #[test]
    fn frame_is_orthonormal() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::new(1.0, 2.0, -3.0).normalize()] {
            let f = Frame::new(n);
            assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5 && f.t.dot(n).abs() < 1e-5);
            assert!((f.s.cross(f.t) - n).length() < 1e-5, "right-handed");
        }
    }

    /// Sample `i` of pixel 1234's stream under Sobol, advanced by `skip` dimensions.
    fn sobol_pair(i: u64, count: u32, skip: u32) -> Vec2 {
        let mut s = Sampler::of(SamplerKind::Sobol).stream(1234, i);
        for _ in 0..skip {
            s.next();
        }
        if skip == 0 {
            s.stratified2(count, 1234)
        } else {
            s.next2()
        }
    }

    /// Whether every elementary interval of 2^a × 2^(m−a) cells holds exactly one of the 2^m points.
    fn is_net(points: &[Vec2]) -> bool {
        let m = points.len().trailing_zeros();
        (0..=m).all(|a| {
            let (nx, ny) = (1usize << a, 1usize << (m - a));
            let mut seen = vec![0u32; nx * ny];
            for p in points {
                seen[(p.y * ny as f32) as usize * nx + (p.x * nx as f32) as usize] += 1;
            }
            seen.iter().all(|&c| c == 1)
        })
    }

    #[test]
    fn sobol_pixel_points_are_stratified() {
        let points: Vec<Vec2> = (0..16).map(|i| sobol_pair(i, 16, 0)).collect();
        let mut cells = [0u32; 16];
        for p in &points {
            cells[(p.y * 4.0) as usize * 4 + (p.x * 4.0) as usize] += 1;
        }
        assert_eq!(cells, [1; 16], "one point per 4×4 cell: {points:?}");
        assert!(is_net(&points), "16 points are a (0,4,2)-net");
        // Every power-of-two prefix is a net, in later (padded) pairs too.
        for (count, skip) in [(4u64, 0u32), (64, 0), (256, 0), (64, 3), (256, 7)] {
            let points: Vec<Vec2> = (0..count).map(|i| sobol_pair(i, count as u32, skip)).collect();
            assert!(is_net(&points), "{count} points after {skip} dimensions");
        }
        // The independent sampler's 16 points are a jittered grid: one per 4×4 cell as well,
        // but not a net (2 × 8 cells).
        let jittered: Vec<Vec2> = (0..16).map(|i| Stream::new(1234, i).stratified2(16, 1234)).collect();
        assert!(!is_net(&jittered));
    }

    /// The smallest t for which `points` (2^m of them) are a (t,m,s)-net in the coordinates
    /// `dims`: every elementary interval of volume 2^(t−m) holds 2^t points.
    fn net_t(points: &[[f32; 4]], dims: &[usize]) -> u32 {
        let m = points.len().trailing_zeros();
        let holds = |t: u32| {
            // Every split of m − t digits over the coordinates.
            let mut splits = vec![vec![]];
            for _ in dims {
                splits = splits
                    .into_iter()
                    .flat_map(|s: Vec<u32>| {
                        let used: u32 = s.iter().sum();
                        (0..=m - t - used).map(move |a| [s.clone(), vec![a]].concat())
                    })
                    .collect();
            }
            splits.into_iter().filter(|s| s.iter().sum::<u32>() == m - t).all(|split| {
                let mut cells = std::collections::HashMap::new();
                for p in points {
                    let cell: Vec<u32> =
                        dims.iter().zip(&split).map(|(&d, &a)| (p[d] * (1u32 << a) as f32) as u32).collect();
                    *cells.entry(cell).or_insert(0u32) += 1;
                }
                cells.len() == 1 << (m - t) && cells.values().all(|&c| c == 1 << t)
            })
        };
        (0..=m).find(|&t| holds(t)).unwrap_or(m)
    }

    /// Pixel 77's 256 camera samples as the path tracer draws them: (sub-pixel x, y, bounce
    /// u, v), the bounce after the light and environment pairs of the write-up scene's layout.
    fn camera_vertex_points(kind: SamplerKind, joint: bool) -> Vec<[f32; 4]> {
        (0..256)
            .map(|i| {
                let mut s = Sampler::of(kind).stream(77, i);
                let pixel = if joint { s.pixel2(256, 77) } else { s.stratified2(256, 77) };
                s.skip(4);
                let bounce = if joint { s.joint2() } else { s.next2() };
                [pixel.x, pixel.y, bounce.x, bounce.y]
            })
            .collect()
    }

    #[test]
    fn the_path_tracers_pixel_and_bounce_pairs_are_one_4d_net() {
        // Padded: each pair a (0,8,2)-net, but paired at random, so the four together are no
        // better than a (5,8,4)-net (intervals of 1/8 of the volume hold 32 points, not ≈ 8).
        let padded = camera_vertex_points(SamplerKind::Sobol, false);
        assert_eq!((net_t(&padded, &[0, 1]), net_t(&padded, &[2, 3])), (0, 0));
        assert!(net_t(&padded, &[0, 1, 2, 3]) > 3, "padded pairs: t = {}", net_t(&padded, &[0, 1, 2, 3]));
        // Joint: the bounce keeps its (0,8,2)-net, the sub-pixel position is a
        // (1,8,2)-net, and the 4-D point set a (3,8,4)-net (Sobol dimensions 0–3).
        let joint = camera_vertex_points(SamplerKind::Sobol, true);
        assert_eq!(net_t(&joint, &[2, 3]), 0, "bounce pair");
        assert_eq!(net_t(&joint, &[0, 1]), 1, "sub-pixel pair");
        assert!(net_t(&joint, &[0, 1, 2, 3]) <= 3, "4-D: t = {}", net_t(&joint, &[0, 1, 2, 3]));
        assert!(net_t(&joint, &[0, 2, 3]) <= 1 && net_t(&joint, &[1, 2, 3]) <= 2);
        // Another pixel's point set is scrambled differently; the independent sampler's draws
        // are the ones it always made.
        let other: Vec<Vec2> = (0..4).map(|i| Sampler::of(SamplerKind::Sobol).stream(78, i).pixel2(256, 78)).collect();
        assert!(other.iter().zip(&joint).all(|(a, b)| a.x != b[0]));
        for i in 0..16 {
            let (mut a, mut b) = (Stream::new(5, i), Stream::new(5, i));
            assert_eq!(a.pixel2(16, 5), b.stratified2(16, 5));
            a.skip(4);
            b.skip(4);
            assert_eq!(a.joint2(), b.next2());
            assert_eq!(a.cosine_hemisphere(Vec2::new(0.3, 0.8)), cosine_hemisphere(Vec2::new(0.3, 0.8)));
        }
    }

    #[test]
    fn concentric_map_is_cosine_weighted_and_keeps_strata_compact() {
        // Moments of the cosine-weighted hemisphere over a fine grid: E[cos θ] = 2/3,
        // E[cos² θ] = 1/2, E[x] = E[y] = 0, every direction of unit length.
        let n = 400;
        let (mut z, mut z2, mut xy) = (0.0f64, 0.0f64, Vec2::ZERO);
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let w = concentric_cosine_hemisphere(u);
                assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0, "{u} -> {w}");
                z += w.z as f64;
                z2 += (w.z * w.z) as f64;
                xy += Vec2::new(w.x, w.y);
            }
        }
        let count = (n * n) as f64;
        assert!(
            (z / count - 2.0 / 3.0).abs() < 1e-4 && (z2 / count - 0.5).abs() < 1e-4,
            "{} {}",
            z / count,
            z2 / count
        );
        assert!(xy.abs().max_element() / (count as f32) < 1e-4);
        assert_eq!(concentric_cosine_hemisphere(Vec2::splat(0.5)), Vec3::Z);
        // Strata stay compact: over the 16 × 16 strata of u, the mean squared diameter of a
        // stratum's image on the disk over its area (2 for a square; the polar map's thin
        // wedges near the normal and long arcs at the rim score far higher).
        let compactness = |map: fn(Vec2) -> Vec3| {
            let mut sum = 0.0;
            for i in 0..16 {
                for j in 0..16 {
                    let outline: Vec<Vec2> = (0..=8)
                        .flat_map(|k| {
                            let t = k as f32 / 8.0;
                            [(t, 0.0), (t, 1.0), (0.0, t), (1.0, t)]
                        })
                        .map(|(a, b)| {
                            let u = (Vec2::new(i as f32 + a, j as f32 + b) / 16.0).min(Vec2::splat(1.0 - 1e-6));
                            let w = map(u);
                            Vec2::new(w.x, w.y)
                        })
                        .collect();
                    let diameter = outline
                        .iter()
                        .flat_map(|a| outline.iter().map(move |b| (*a - *b).length()))
                        .fold(0.0f32, f32::max);
                    sum += diameter * diameter / (PI / 256.0);
                }
            }
            sum / 256.0
        };
        let (concentric, polar) = (compactness(concentric_cosine_hemisphere), compactness(cosine_hemisphere));
        assert!(concentric < 3.0 && polar > 1.5 * concentric, "concentric {concentric}, polar {polar}");
    }

    #[test]
    fn sobol_pairs_of_different_dimensions_and_pixels_are_decorrelated() {
        // The same sample of two pixels, or two pairs of one sample, must not repeat a point.
        let a = sobol_pair(5, 16, 0);
        let b = Sampler::of(SamplerKind::Sobol).stream(1235, 5).next2();
        let c = sobol_pair(5, 16, 2);
        assert!(a != b && a != c && b != c, "{a} {b} {c}");
        // Counts that are not powers of two are prefixes: in range, and the mean is right.
        let n = 1000;
        let mean = (0..n).map(|i| sobol_pair(i, n as u32, 0)).sum::<Vec2>() / n as f32;
        assert!((mean - Vec2::splat(0.5)).abs().max_element() < 0.01, "{mean}");
        let seeded = Sampler { seed: 9, ..Sampler::of(SamplerKind::Sobol) }.stream(1234, 5).next2();
        assert_ne!(seeded, a, "the seed changes the scramble");
    }

    #[test]
    fn sobol_error_falls_faster_than_independent_error() {
        // The area of a disk (a discontinuous 2-D integrand, like a shadow edge) from `n` points,
        // squared error averaged over 256 domains: Owen-scrambled Sobol's variance falls as
        // n^-1.5 (Owen 1998), hash numbers' as n^-1.
        let mse = |kind: SamplerKind, n: u64| {
            let sampler = Sampler::of(kind);
            let area = PI * 0.4 * 0.4;
            let sq: f64 = (0..256u64)
                .map(|domain| {
                    let inside = (0..n).filter(|&i| (sampler.stream(domain, i).next2() - 0.5).length() < 0.4).count();
                    (inside as f64 / n as f64 - area as f64).powi(2)
                })
                .sum();
            sq / 256.0
        };
        let (independent, sobol) = (mse(SamplerKind::Independent, 256), mse(SamplerKind::Sobol, 256));
        assert!(sobol < 0.15 * independent, "MSE at 256 points: Sobol {sobol}, independent {independent}");
        let (sobol_64, sobol_1024) = (mse(SamplerKind::Sobol, 64), mse(SamplerKind::Sobol, 1024));
        assert!(sobol_1024 < sobol_64 / 24.0, "16× the points: MSE {sobol_64} -> {sobol_1024}");
    }

    #[test]
    fn sobol_falls_back_to_hash_numbers_out_of_range() {
        let sobol = Sampler::of(SamplerKind::Sobol);
        let mut deep = sobol.stream(3, 2);
        let mut hashed = Stream::new(3, 2);
        for _ in 0..SOBOL_DIMENSIONS {
            deep.next();
            hashed.next();
        }
        assert_eq!(deep.next2(), hashed.next2(), "past SOBOL_DIMENSIONS");
        let late = SOBOL_SAMPLES + 1;
        assert_eq!(sobol.stream(3, late).next2(), Stream::new(3, late).next2(), "past SOBOL_SAMPLES");
        assert_ne!(sobol.stream(3, 2).next2(), Stream::new(3, 2).next2());
    }

    #[test]
    fn sampler_defaults_and_seed_zero_keep_the_recorded_streams() {
        use crate::settings::{Parameters, SettingValue};
        let independent = Sampler::of(SamplerKind::Independent);
        assert_eq!(independent.stream(7, 3).next(), Stream::new(7, 3).next());
        let d = Sampler::default();
        assert_eq!(d.seed, 0);
        assert_eq!(SamplerKind::read(&Sampler::SPECS[0], &Parameters::default()), Ok(d.kind));
        let flags = [("sampler".to_string(), "halton".to_string())];
        let e = Sampler::from_parameters(&Parameters::flags(&flags)).unwrap_err();
        assert!(e.to_string().contains("sobol, independent"), "{e}");
    }

    #[test]
    fn a_domains_first_pairs_are_its_streams_first_pairs() {
        for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
            for seed in [0, 7] {
                let sampler = Sampler { kind, seed };
                let domain = sampler.domain(0x1234_5678_9abc);
                for sample in [0, 1, 2, 5, 511, SOBOL_SAMPLES - 1, SOBOL_SAMPLES, SOBOL_SAMPLES + 3] {
                    let mut stream = sampler.stream(0x1234_5678_9abc, sample);
                    let u = stream.next2();
                    let (v, mut after) = domain.first_pair(sample);
                    assert_eq!(u.to_array().map(f32::to_bits), v.to_array().map(f32::to_bits), "{kind:?} {sample}");
                    for _ in 0..4 {
                        assert_eq!(stream.next2(), after.next2());
                    }
                    let (mut plain, mut shared) = (sampler.stream(0x1234_5678_9abc, sample), domain.stream(sample));
                    assert_eq!(plain.next(), shared.next());
                }
            }
        }
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let mut a = Stream::new(7, 3);
        let mut b = Stream::new(7, 3);
        let mut c = Stream::new(7, 4);
        let (x, y, z) = (a.next(), b.next(), c.next());
        assert_eq!(x, y);
        assert_ne!(x, z);
        let mean: f32 = (0..10000).map(|i| Stream::new(1, i).next()).sum::<f32>() / 10000.0;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
    }
}
