//! Pixel reconstruction filters, applied by importance sampling (docs/rendering.md, "Pixel
//! filters"; pbrt-v4's `FilterSampler` does the same): a camera sample's offset from its
//! pixel's centre is drawn with density proportional to the filter, so every sample weighs the
//! same and a pixel stays the mean of its own samples. Its expected value is the filtered image
//! (∫ f(x − p) L(x) dx / ∫ f) that splatting renderers (Mitsuba) converge to, while tiles,
//! threads and farm steps still see each pixel alone.
//!
//! The filters are separable and positive: a box, a tent (pbrt's `triangle`, Mitsuba's `tent`)
//! and the Gaussian less its value at the radius (pbrt-v3/v4's and Mitsuba's `gaussian`,
//! f(x) = max(0, e^(−x²/2σ²) − e^(−r²/2σ²))). The one-pixel box draws exactly the offsets it
//! is given, so images made with it are those of a renderer without filters.
use glam::Vec2;

/// A pixel filter as a scene names it: radii in pixels along x and y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FilterDesc {
    /// Uniform over [−r, r]; r = ½ is the pixel itself.
    Box { radius: Vec2 },
    /// max(0, r − |x|) along each axis.
    Tent { radius: Vec2 },
    /// max(0, e^(−x²/2σ²) − e^(−r²/2σ²)) along each axis.
    Gaussian { radius: Vec2, sigma: f32 },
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
        }
    }

    /// Whether this is the one-pixel box, whose samples stay inside their pixel.
    pub fn is_pixel_box(&self) -> bool {
        *self == FilterDesc::default()
    }
}

/// Nodes of a Gaussian's tabulated distribution along one axis.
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
    /// A density that is linear between the tabulated nodes of the filter (`values`, spread
    /// evenly over [−radius, radius]), with its running integral `cumulative`; `guide[k]`, the
    /// segment where u = k / [`GUIDE_BUCKETS`] falls, starts the search of every u above it.
    Table {
        radius: f64,
        values: Vec<f64>,
        cumulative: Vec<f64>,
        guide: Vec<usize>,
    },
}

impl Axis {
    fn gaussian(radius: f32, sigma: f32) -> Axis {
        let (r, s) = (radius as f64, sigma as f64);
        let g = |x: f64| (-x * x / (2.0 * s * s)).exp();
        let step = 2.0 * r / (TABLE_NODES - 1) as f64;
        let values: Vec<f64> = (0..TABLE_NODES).map(|i| (g(-r + step * i as f64) - g(r)).max(0.0)).collect();
        let mut cumulative = Vec::with_capacity(TABLE_NODES);
        cumulative.push(0.0);
        for pair in values.windows(2) {
            let last = *cumulative.last().unwrap_or(&0.0);
            cumulative.push(last + 0.5 * step * (pair[0] + pair[1]));
        }
        let total = cumulative[TABLE_NODES - 1];
        let guide =
            (0..=GUIDE_BUCKETS).map(|k| segment(&cumulative, k as f64 / GUIDE_BUCKETS as f64 * total, 0)).collect();
        Axis::Table { radius: r, values, cumulative, guide }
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
            Axis::Table { radius, values, cumulative, guide } => {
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

/// A pixel filter ready to draw sample positions ([`PixelFilter::offset`]).
#[derive(Clone, Debug)]
pub struct PixelFilter {
    /// The one-pixel box: offsets pass through unchanged (decided once, not per sample).
    pixel_box: bool,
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
        };
        PixelFilter { pixel_box: desc.is_pixel_box(), x, y }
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

    /// Offsets of `n` evenly spread u along x (y fixed at ½).
    fn offsets(filter: &PixelFilter, n: usize) -> Vec<f64> {
        (0..n).map(|i| filter.offset(Vec2::new((i as f32 + 0.5) / n as f32, 0.5)).x as f64 - 0.5).collect()
    }

    /// The filter's own mean of x² over [−r, r], by the midpoint rule.
    fn second_moment(f: impl Fn(f64) -> f64, r: f64) -> f64 {
        let n = 200_000;
        let h = 2.0 * r / n as f64;
        let (mut m0, mut m2) = (0.0, 0.0);
        for i in 0..n {
            let x = -r + h * (i as f64 + 0.5);
            m0 += f(x);
            m2 += f(x) * x * x;
        }
        m2 / m0
    }

    #[test]
    fn the_pixel_box_returns_its_offsets_unchanged() {
        let f = PixelFilter::new(&FilterDesc::default());
        for u in [Vec2::ZERO, Vec2::new(0.25, 0.75), Vec2::new(0.999_999, 0.1)] {
            assert_eq!(f.offset(u), u);
        }
    }

    /// Drawn offsets have the filter's spread (its second moment) and stay within its radius;
    /// equal-mass quantiles are monotone and symmetric about the centre.
    #[test]
    fn offsets_are_distributed_as_the_filter() {
        let (r, sigma) = (1.5f64, 0.5f64);
        let gauss =
            move |x: f64| ((-x * x / (2.0 * sigma * sigma)).exp() - (-r * r / (2.0 * sigma * sigma)).exp()).max(0.0);
        /// A filter, its formula along one axis and its radius.
        type Case = (FilterDesc, Box<dyn Fn(f64) -> f64>, f64);
        let cases: [Case; 3] = [
            (FilterDesc::Gaussian { radius: Vec2::splat(1.5), sigma: 0.5 }, Box::new(gauss), 1.5),
            (FilterDesc::Tent { radius: Vec2::splat(2.0) }, Box::new(|x: f64| (2.0 - x.abs()).max(0.0)), 2.0),
            (FilterDesc::Box { radius: Vec2::splat(1.0) }, Box::new(|_| 1.0), 1.0),
        ];
        for (desc, f, radius) in cases {
            let drawn = offsets(&PixelFilter::new(&desc), 20_000);
            let moment = drawn.iter().map(|x| x * x).sum::<f64>() / drawn.len() as f64;
            let expected = second_moment(f, radius);
            assert!((moment / expected - 1.0).abs() < 2e-3, "{desc:?}: {moment} against {expected}");
            assert!(drawn.iter().all(|x| x.abs() <= radius + 1e-5), "{desc:?}");
            assert!(drawn.windows(2).all(|w| w[0] <= w[1]), "{desc:?}: not monotone");
            let n = drawn.len();
            assert!((0..n / 2).all(|i| (drawn[i] + drawn[n - 1 - i]).abs() < 1e-4), "{desc:?}: not symmetric");
        }
    }

    /// A σ that is wrong by 5 % is seen: the moment check is tight enough to fail.
    #[test]
    fn a_wrong_gaussian_width_is_seen() {
        let drawn =
            offsets(&PixelFilter::new(&FilterDesc::Gaussian { radius: Vec2::splat(1.5), sigma: 0.525 }), 20_000);
        let moment = drawn.iter().map(|x| x * x).sum::<f64>() / drawn.len() as f64;
        let g = |x: f64| ((-x * x / 0.5).exp() - (-1.5f64 * 1.5 / 0.5).exp()).max(0.0);
        assert!((moment / second_moment(g, 1.5) - 1.0).abs() > 0.02);
    }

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

    #[test]
    fn radii_apply_per_axis() {
        let f = PixelFilter::new(&FilterDesc::Box { radius: Vec2::new(1.0, 2.0) });
        assert_eq!(f.offset(Vec2::ZERO), Vec2::new(-0.5, -1.5));
    }
}
