//! Pixel reconstruction filters, applied by importance sampling (docs/rendering.md, "Pixel
//! filters"; pbrt-v4's `FilterSampler` does the same): a camera sample's offset from its
//! pixel's centre is drawn with density proportional to |f|, so a sample's weight is only the
//! sign of f there ([`PixelFilter::weight_at`]) and a pixel is the weighted mean of its own
//! samples, Σ wᵢ Lᵢ / Σ wᵢ ([`PixelFilter::pixel_mean`]; the positive samples alone where a
//! few samples' signs nearly cancel). Its expected value is the filtered image
//! (∫ f(x − p) L(x) dx / ∫ f) that splatting renderers (Mitsuba) converge to, while tiles,
//! threads and farm steps still see each pixel alone.
//!
//! The filters are separable: a box, a tent (pbrt's `triangle`, Mitsuba's `tent`), the Gaussian
//! less its value at the radius (pbrt-v3/v4's and Mitsuba's `gaussian`, f(x) = max(0,
//! e^(−x²/2σ²) − e^(−r²/2σ²))), and two with negative lobes: Mitchell and Netravali's cubic
//! (pbrt's and Mitsuba's `mitchell`, Mitsuba's `catmullrom`) and the Lanczos-windowed sinc
//! (pbrt's `sinc`, Mitsuba's `lanczos`). Positive filters weigh every sample 1, so their pixels
//! are plain means. The one-pixel box draws exactly the offsets it is given, so images made
//! with it are those of a renderer without filters.
use glam::{Vec2, Vec3};

/// A pixel filter as a scene names it: radii in pixels along x and y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FilterDesc {
    /// Uniform over [−r, r]; r = ½ is the pixel itself.
    Box { radius: Vec2 },
    /// max(0, r − |x|) along each axis.
    Tent { radius: Vec2 },
    /// max(0, e^(−x²/2σ²) − e^(−r²/2σ²)) along each axis.
    Gaussian { radius: Vec2, sigma: f32 },
    /// Mitchell and Netravali's cubic with parameters B and C, its support [−2, 2] stretched
    /// to [−r, r] along each axis (Mitchell & Netravali 1988; pbrt's `MitchellFilter`).
    Mitchell { radius: Vec2, b: f32, c: f32 },
    /// sinc(x)·sinc(x/τ) on [−r, r] along each axis, sinc(t) = sin(πt)/(πt) (pbrt-v3/v4's
    /// `LanczosSincFilter`; Mitsuba's `lanczos` with τ = r = its lobes).
    LanczosSinc { radius: Vec2, tau: f32 },
}

impl Default for FilterDesc {
    /// The one-pixel box (pbrt-v3's default, and that of OBJ, PLY and glTF scenes; pbrt-v4 and
    /// Mitsuba files that name no filter get their renderers' Gaussian instead).
    fn default() -> Self {
        FilterDesc::Box { radius: Vec2::splat(0.5) }
    }
}

impl FilterDesc {
    /// The filter's name and parameters, for `info` and notes.
    pub fn describe(&self) -> String {
        let radius = |r: Vec2| if r.x == r.y { format!("{}", r.x) } else { format!("{} × {}", r.x, r.y) };
        match self {
            FilterDesc::Box { radius: r } => format!("box filter, radius {}", radius(*r)),
            FilterDesc::Tent { radius: r } => format!("tent filter, radius {}", radius(*r)),
            FilterDesc::Gaussian { radius: r, sigma } => {
                format!("gaussian filter, radius {}, sigma {sigma}", radius(*r))
            }
            FilterDesc::Mitchell { radius: r, b, c } => {
                format!("mitchell filter, radius {}, B {b}, C {c}", radius(*r))
            }
            FilterDesc::LanczosSinc { radius: r, tau } => {
                format!("lanczos sinc filter, radius {}, tau {tau}", radius(*r))
            }
        }
    }

    /// Whether this is the one-pixel box, whose samples stay inside their pixel.
    pub fn is_pixel_box(&self) -> bool {
        *self == FilterDesc::default()
    }
}

/// Nodes of a tabulated filter's distribution along one axis.
const TABLE_NODES: usize = 513;

/// Buckets of u in a table's guide (a power of two, so k / `GUIDE_BUCKETS` is exact).
const GUIDE_BUCKETS: usize = 256;

/// How one axis draws an offset from the pixel's centre.
#[derive(Clone, Debug)]
enum Axis {
    Box {
        radius: f32,
    },
    Tent {
        radius: f32,
    },
    /// A density that is linear between the tabulated nodes of |f| (`values`, spread evenly
    /// over [−radius, radius]), with its running integral `cumulative`; `guide[k]`, the
    /// segment where u = k / [`GUIDE_BUCKETS`] falls, starts the search of every u above it.
    /// `signs`: a filter with negative lobes, whose sign weighs the samples.
    Table {
        radius: f64,
        values: Vec<f64>,
        cumulative: Vec<f64>,
        guide: Vec<usize>,
        signs: Option<Signs>,
    },
}

/// A profile with negative lobes and the distances |x| from the centre where it changes sign
/// (sorted), so a sample's sign is found by comparisons, without evaluating the profile (two
/// sines for the Lanczos sinc).
#[derive(Clone, Debug)]
struct Signs {
    lobes: Lobes,
    changes: Vec<f64>,
    /// The profile's sign at the centre.
    centre: f32,
}

/// Intervals of [0, r] scanned for sign changes; a lobe narrower than r / `SIGN_SCAN` (a
/// negligible share of the filter's mass) can be missed.
const SIGN_SCAN: usize = 8192;

impl Signs {
    fn new(lobes: Lobes, radius: f64) -> Signs {
        let sign = |x: f64| lobes.value(x) < 0.0;
        let step = radius / SIGN_SCAN as f64;
        let mut changes = Vec::new();
        for i in 0..SIGN_SCAN {
            let (mut a, mut b) = (step * i as f64, step * (i + 1) as f64);
            if sign(a) == sign(b) {
                continue;
            }
            // Bisection to f64 precision: the first x past a with b's sign.
            for _ in 0..64 {
                let m = 0.5 * (a + b);
                if sign(m) == sign(a) {
                    a = m;
                } else {
                    b = m;
                }
            }
            changes.push(b);
        }
        Signs { lobes, changes, centre: if sign(0.0) { -1.0 } else { 1.0 } }
    }

    /// The sign at offset `x` from the centre: the centre's, flipped at each change below |x|.
    #[inline]
    fn at(&self, x: f32) -> f32 {
        let x = x.abs() as f64;
        let flips = self.changes.iter().take_while(|&&c| c <= x).count();
        if flips % 2 == 0 {
            self.centre
        } else {
            -self.centre
        }
    }
}

/// A one-axis profile with negative lobes.
#[derive(Clone, Copy, Debug)]
enum Lobes {
    /// [`FilterDesc::Mitchell`]'s cubic on [−radius, radius].
    Mitchell { radius: f64, b: f64, c: f64 },
    /// [`FilterDesc::LanczosSinc`] on [−radius, radius].
    LanczosSinc { radius: f64, tau: f64 },
}

impl Lobes {
    /// The profile at offset `x` from the pixel's centre.
    fn value(&self, x: f64) -> f64 {
        match *self {
            Lobes::Mitchell { radius, b, c } => mitchell(2.0 * x / radius, b, c),
            Lobes::LanczosSinc { radius, tau } if x.abs() <= radius => sinc(x) * sinc(x / tau),
            Lobes::LanczosSinc { .. } => 0.0,
        }
    }
}

/// Mitchell and Netravali's cubic (1988, eq. 8) at `x`, zero outside [−2, 2].
fn mitchell(x: f64, b: f64, c: f64) -> f64 {
    let x = x.abs();
    let cubic = if x <= 1.0 {
        (12.0 - 9.0 * b - 6.0 * c) * x * x * x + (-18.0 + 12.0 * b + 6.0 * c) * x * x + (6.0 - 2.0 * b)
    } else if x <= 2.0 {
        (-b - 6.0 * c) * x * x * x + (6.0 * b + 30.0 * c) * x * x + (-12.0 * b - 48.0 * c) * x + (8.0 * b + 24.0 * c)
    } else {
        0.0
    };
    cubic / 6.0
}

/// sin(πx)/(πx), 1 at 0.
fn sinc(x: f64) -> f64 {
    let t = std::f64::consts::PI * x;
    if t.abs() < 1e-8 {
        1.0
    } else {
        t.sin() / t
    }
}

impl Axis {
    fn gaussian(radius: f32, sigma: f32) -> Axis {
        let (r, s) = (radius as f64, sigma as f64);
        let g = |x: f64| (-x * x / (2.0 * s * s)).exp();
        Axis::table(r, |x| (g(x) - g(r)).max(0.0), None)
    }

    /// The table of a filter with negative lobes: |f| is sampled, f's sign weighs.
    fn lobed(lobes: Lobes) -> Axis {
        let radius = match lobes {
            Lobes::Mitchell { radius, .. } | Lobes::LanczosSinc { radius, .. } => radius,
        };
        Axis::table(radius, |x| lobes.value(x).abs(), Some(Signs::new(lobes, radius)))
    }

    /// The table of the density `density` (non-negative) on [−r, r].
    fn table(r: f64, density: impl Fn(f64) -> f64, signs: Option<Signs>) -> Axis {
        let step = 2.0 * r / (TABLE_NODES - 1) as f64;
        let values: Vec<f64> = (0..TABLE_NODES).map(|i| density(-r + step * i as f64)).collect();
        let mut cumulative = Vec::with_capacity(TABLE_NODES);
        cumulative.push(0.0);
        for pair in values.windows(2) {
            let last = *cumulative.last().unwrap_or(&0.0);
            cumulative.push(last + 0.5 * step * (pair[0] + pair[1]));
        }
        let total = cumulative[TABLE_NODES - 1];
        let guide =
            (0..=GUIDE_BUCKETS).map(|k| segment(&cumulative, k as f64 / GUIDE_BUCKETS as f64 * total, 0)).collect();
        Axis::Table { radius: r, values, cumulative, guide, signs }
    }

    /// ∫|f| / ∫f along this axis: 1 for positive filters (trapezoids over the table's nodes).
    fn mass_ratio(&self) -> f64 {
        let Axis::Table { radius, cumulative, signs: Some(Signs { lobes, .. }), .. } = self else { return 1.0 };
        let step = 2.0 * radius / (TABLE_NODES - 1) as f64;
        let signed: f64 = (0..TABLE_NODES - 1)
            .map(|i| {
                0.5 * step * (lobes.value(-radius + step * i as f64) + lobes.value(-radius + step * (i + 1) as f64))
            })
            .sum();
        cumulative[TABLE_NODES - 1] / signed
    }

    /// The sign of the filter at offset `x` from the centre: 1 for positive filters.
    fn sign_at(&self, x: f32) -> f32 {
        match self {
            Axis::Table { signs: Some(signs), .. } => signs.at(x),
            _ => 1.0,
        }
    }

    /// The offset from the pixel's centre drawn from `u` ∈ [0, 1).
    fn offset(&self, u: f32) -> f32 {
        match self {
            Axis::Box { radius } => (u - 0.5) * 2.0 * radius,
            // The tent's inverse CDF, each half a quadratic.
            Axis::Tent { radius } => {
                if u < 0.5 {
                    radius * ((2.0 * u).sqrt() - 1.0)
                } else {
                    radius * (1.0 - (2.0 - 2.0 * u).max(0.0).sqrt())
                }
            }
            Axis::Table { radius, values, cumulative, guide, .. } => {
                let total = cumulative[cumulative.len() - 1];
                let target = u as f64 * total;
                let bucket = ((u as f64 * GUIDE_BUCKETS as f64) as usize).min(GUIDE_BUCKETS);
                let i = segment(cumulative, target, guide[bucket]);
                let step = 2.0 * radius / (values.len() - 1) as f64;
                // Inside the segment the density is f_i + (f_{i+1} − f_i)·s/step; its integral
                // from 0 to s, f_i·s + a·s² with a = (f_{i+1} − f_i)/(2·step), is the rest.
                let (f0, a) = (values[i], (values[i + 1] - values[i]) / (2.0 * step));
                let rest = (target - cumulative[i]).max(0.0);
                let root = f0 + (f0 * f0 + 4.0 * a * rest).max(0.0).sqrt();
                let s = if root > 0.0 { (2.0 * rest / root).min(step) } else { 0.0 };
                (-radius + step * i as f64 + s) as f32
            }
        }
    }
}

/// The segment of a running integral `cumulative` that holds `target`: its last node at or
/// below it (the first segment, or the last, beyond the ends), searched up from `from`, a
/// segment at or below the answer.
fn segment(cumulative: &[f64], target: f64, from: usize) -> usize {
    let last = cumulative.len() - 2;
    let mut i = from.min(last);
    while i < last && cumulative[i + 1] <= target {
        i += 1;
    }
    i
}

/// How a pixel's samples make its value ([`PixelFilter::pixel_mean`]), from the sums of those
/// of weight +1 and −1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelMean {
    /// Σ L / n: every sample weighs 1 (positive filters).
    Plain(u32),
    /// (Σ₊ L − Σ₋ L) / (n₊ − n₋): the weighted mean.
    Weighted(f32),
    /// Σ₊ L / n₊: the weights nearly cancel; the positive samples alone.
    Positive(f32),
    /// Σ₋ L / n₋: no sample weighs +1; the others, as if they did.
    Negative(f32),
}

impl PixelMean {
    /// The pixel's value from the sums of its samples of weight +1 (`plus`) and −1 (`minus`).
    #[inline]
    pub fn of(self, plus: Vec3, minus: Vec3) -> Vec3 {
        match self {
            PixelMean::Plain(n) => plus / n as f32,
            PixelMean::Weighted(sum) => (plus - minus) / sum,
            PixelMean::Positive(n) => plus / n,
            PixelMean::Negative(n) => minus / n,
        }
    }

    /// The share of the pixel of one of its samples, of weight `weight` (±1): what its value
    /// is multiplied by in [`PixelMean::of`].
    #[inline]
    pub fn share(self, weight: f32) -> f32 {
        match self {
            PixelMean::Plain(n) => 1.0 / n as f32,
            PixelMean::Weighted(sum) => weight / sum,
            PixelMean::Positive(n) if weight > 0.0 => 1.0 / n,
            PixelMean::Negative(n) if weight < 0.0 => 1.0 / n,
            PixelMean::Positive(_) | PixelMean::Negative(_) => 0.0,
        }
    }
}

/// A pixel filter ready to draw sample positions ([`PixelFilter::offset`]).
#[derive(Clone, Debug)]
pub struct PixelFilter {
    /// The one-pixel box: offsets pass through unchanged (decided once, not per sample).
    pixel_box: bool,
    /// Whether some sample weighs −1 (a filter with negative lobes).
    signed: bool,
    /// ∫|f| / ∫f over the plane (1 for positive filters).
    mass_ratio: f32,
    x: Axis,
    y: Axis,
}

impl PixelFilter {
    pub fn new(desc: &FilterDesc) -> PixelFilter {
        let (x, y) = match *desc {
            FilterDesc::Box { radius } => (Axis::Box { radius: radius.x }, Axis::Box { radius: radius.y }),
            FilterDesc::Tent { radius } => (Axis::Tent { radius: radius.x }, Axis::Tent { radius: radius.y }),
            FilterDesc::Gaussian { radius, sigma } => {
                (Axis::gaussian(radius.x, sigma), Axis::gaussian(radius.y, sigma))
            }
            FilterDesc::Mitchell { radius, b, c } => {
                let axis = |r: f32| Axis::lobed(Lobes::Mitchell { radius: r as f64, b: b as f64, c: c as f64 });
                (axis(radius.x), axis(radius.y))
            }
            FilterDesc::LanczosSinc { radius, tau } => {
                let axis = |r: f32| Axis::lobed(Lobes::LanczosSinc { radius: r as f64, tau: tau as f64 });
                (axis(radius.x), axis(radius.y))
            }
        };
        let signed = matches!(desc, FilterDesc::Mitchell { .. } | FilterDesc::LanczosSinc { .. });
        let mass_ratio = (x.mass_ratio() * y.mass_ratio()) as f32;
        PixelFilter { pixel_box: desc.is_pixel_box(), signed, mass_ratio, x, y }
    }

    /// Whether samples can weigh −1 (the filter has negative lobes); else every weight is 1.
    pub fn is_signed(&self) -> bool {
        self.signed
    }

    /// ∫|f| / ∫f over the plane: 1 for positive filters, above 1 for those with negative
    /// lobes (infinite or negative where the lobes cancel the filter's mass).
    pub fn mass_ratio(&self) -> f32 {
        self.mass_ratio
    }

    /// [`PixelFilter::pixel_mean`] of a pixel whose samples weigh `weights` (each ±1).
    pub fn mean_of(&self, weights: impl IntoIterator<Item = f32>) -> PixelMean {
        let (mut positive, mut negative) = (0, 0);
        for w in weights {
            if w < 0.0 {
                negative += 1;
            } else {
                positive += 1;
            }
        }
        self.pixel_mean(positive, negative)
    }

    /// The share of pixels of `spp` samples that [`PixelFilter::pixel_mean`] makes from their
    /// positive samples alone, were the samples' signs independent (the binomial law; stratified
    /// samples fall back less often): 0 for positive filters. A sample weighs −1 with chance
    /// q = pₓ(1 − p_y) + p_y(1 − pₓ), pₐ = (ρₐ − 1)/(2ρₐ) with ρₐ = ∫|f|/∫f along axis a.
    pub fn positive_part_share(&self, spp: u32) -> f64 {
        if !self.signed || spp > 1 << 16 {
            return 0.0;
        }
        let p = |axis: &Axis| {
            let ratio = axis.mass_ratio();
            (ratio - 1.0) / (2.0 * ratio)
        };
        let (px, py) = (p(&self.x), p(&self.y));
        let q = (px * (1.0 - py) + py * (1.0 - px)).clamp(1e-300, 1.0 - 1e-16);
        let n = spp as f64;
        let mut log_choose = 0.0; // ln C(n, k), built up k by k
        let mut share = 0.0;
        for k in 0..=spp {
            if k > 0 {
                log_choose += ((n - k as f64 + 1.0) / k as f64).ln();
            }
            if !matches!(self.pixel_mean(spp - k, k), PixelMean::Weighted(_)) {
                share += (log_choose + k as f64 * q.ln() + (n - k as f64) * (1.0 - q).ln()).exp();
            }
        }
        share.min(1.0)
    }

    /// The weight of a camera sample at raster `offset` from its pixel's top-left corner
    /// ([`PixelFilter::offset`]): the sign of the filter there, ±1 (1 for positive filters).
    #[inline]
    pub fn weight_at(&self, offset: Vec2) -> f32 {
        if !self.signed {
            return 1.0;
        }
        self.x.sign_at(offset.x - 0.5) * self.y.sign_at(offset.y - 0.5)
    }

    /// How a pixel of `positive` samples of weight +1 and `negative` of weight −1 is averaged:
    /// the plain mean for positive filters; for a signed filter the weighted mean, unless its
    /// weight sum n₊ − n₋ falls below half its expected value n·∫f/∫|f| (few samples, whose
    /// signs nearly cancel: a flat region would read far from its value, or divide by zero),
    /// where the positive samples alone make the pixel (a positive filter there; the chance of
    /// it falls exponentially with the sample count).
    #[inline]
    pub fn pixel_mean(&self, positive: u32, negative: u32) -> PixelMean {
        let n = positive + negative;
        if !self.signed {
            return PixelMean::Plain(n);
        }
        let sum = positive as f32 - negative as f32;
        if sum > 0.0 && sum >= 0.5 * n as f32 / self.mass_ratio {
            PixelMean::Weighted(sum)
        } else if positive > 0 {
            PixelMean::Positive(positive as f32)
        } else {
            PixelMean::Negative(negative as f32)
        }
    }

    /// The raster offset from a pixel's top-left corner of the camera sample drawn from `u` ∈
    /// [0, 1)²: distributed as the filter about the pixel's centre; `u` itself for the
    /// one-pixel box. Stratified `u` stay stratified (each axis is a monotone map).
    pub fn offset(&self, u: Vec2) -> Vec2 {
        if self.pixel_box {
            return u;
        }
        Vec2::new(0.5 + self.x.offset(u.x), 0.5 + self.y.offset(u.y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guided search finds the segment a binary search finds, for every u.
    #[test]
    fn the_guide_finds_the_segment_a_binary_search_finds() {
        let Axis::Table { cumulative, guide, .. } = Axis::gaussian(1.5, 0.5) else { panic!("a table") };
        let total = cumulative[cumulative.len() - 1];
        for i in 0..100_000 {
            let u = i as f32 / 100_000.0;
            let target = u as f64 * total;
            let bucket = ((u as f64 * GUIDE_BUCKETS as f64) as usize).min(GUIDE_BUCKETS);
            let binary = cumulative.partition_point(|&c| c <= target).clamp(1, cumulative.len() - 1) - 1;
            assert_eq!(segment(&cumulative, target, guide[bucket]), binary, "u {u}");
        }
    }
}
