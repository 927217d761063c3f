//! The environment: radiance arriving from infinitely far away along directions that leave the
//! scene — a constant (pbrt's `infinite` light without a map) plus any lat-long maps.
//!
//! A map uses pbrt-v3's equirectangular layout in light space: image x = φ/2π with
//! φ = atan2(y, x), image y (from the top row) = θ/π with θ = acos z, so the top row is +z;
//! light space is the CTM at the `LightSource` (pbrt-scenes rotate +z to their up axis).
//! Directions are importance-sampled from a piecewise-constant 2D distribution over the map
//! weighted by sin θ (pbrt's `InfiniteAreaLight`; Pharr, Jakob & Humphreys, *PBR* 3rd ed.,
//! §13.6.7 and §14.2.4). A square map is read in pbrt-v4's equal-area octahedral layout
//! (Clarberg, "Fast equal-area mapping of the (hemi)sphere using SIMD", JGT 2008), where
//! dω = 4π dx dy, so its density needs no sin θ.
use crate::texture::Image;
use glam::{Mat3, Vec2, Vec3};
use irrgrad_math::metrics::luminance;
use std::f32::consts::{PI, TAU};
use std::sync::Arc;

/// A piecewise-constant density on [0, 1): `func` over `n` equal cells, with its CDF.
#[derive(Clone, Debug)]
struct Distribution1D {
    func: Vec<f32>,
    /// cdf[i] = ∫₀^{i/n} f / ∫₀¹ f, cdf[n] = 1.
    cdf: Vec<f64>,
    /// ∫₀¹ f (the mean of `func`).
    integral: f64,
}

impl Distribution1D {
    /// A zero function samples uniformly.
    fn new(func: Vec<f32>) -> Distribution1D {
        let n = func.len();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0);
        let mut sum = 0.0f64;
        for &f in &func {
            sum += f.max(0.0) as f64 / n as f64;
            cdf.push(sum);
        }
        let integral = sum;
        if integral > 0.0 {
            for c in &mut cdf {
                *c /= integral;
            }
        } else {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f64 / n as f64;
            }
        }
        Distribution1D { func, cdf, integral }
    }

    /// Density of cell `i` relative to the uniform one (pdf on [0, 1)).
    fn pdf(&self, i: usize) -> f64 {
        if self.integral > 0.0 {
            self.func[i].max(0.0) as f64 / self.integral
        } else {
            1.0
        }
    }

    /// A point x ∈ [0, 1) with density `pdf(cell)`, and its cell: inverts the CDF.
    fn sample(&self, u: f32) -> (f32, usize) {
        let u = u as f64;
        let n = self.func.len();
        // Last cell whose start is <= u (cells of zero width are never chosen).
        let i = self.cdf.partition_point(|&c| c <= u).saturating_sub(1).min(n - 1);
        let width = self.cdf[i + 1] - self.cdf[i];
        let frac = if width > 0.0 { ((u - self.cdf[i]) / width).clamp(0.0, 1.0) } else { 0.5 };
        let x = ((i as f64 + frac) / n as f64).min(1.0 - f64::EPSILON);
        (x as f32, i)
    }
}

/// A 2D piecewise-constant density on [0, 1)²: a marginal over rows, a conditional per row.
#[derive(Clone, Debug)]
struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
    width: usize,
}

impl Distribution2D {
    fn new(func: &[f32], width: usize) -> Distribution2D {
        let rows: Vec<Distribution1D> = func.chunks_exact(width).map(|r| Distribution1D::new(r.to_vec())).collect();
        let marginal = Distribution1D::new(rows.iter().map(|r| r.integral as f32).collect());
        Distribution2D { rows, marginal, width }
    }

    fn sample(&self, u: Vec2) -> (Vec2, f64) {
        let (y, row) = self.marginal.sample(u.y);
        let (x, col) = self.rows[row].sample(u.x);
        (Vec2::new(x, y), self.pdf_cell(col, row))
    }

    fn pdf_cell(&self, col: usize, row: usize) -> f64 {
        self.marginal.pdf(row) * self.rows[row].pdf(col)
    }

    fn pdf(&self, p: Vec2) -> f64 {
        let height = self.rows.len();
        let col = ((p.x * self.width as f32) as usize).min(self.width - 1);
        let row = ((p.y * height as f32) as usize).min(height - 1);
        self.pdf_cell(col, row)
    }
}

/// How a map's image covers the sphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapLayout {
    /// pbrt-v3's equirectangular map: x = φ/2π, y = θ/π (top row +z).
    LatLong,
    /// pbrt-v4's equal-area octahedral square (its only layout; square images).
    EqualArea,
}

impl MapLayout {
    /// pbrt-v4 maps are square (equal-area); pbrt-v3's lat-long maps are 2:1.
    pub fn of(image: &Image) -> MapLayout {
        if image.width == image.height {
            MapLayout::EqualArea
        } else {
            MapLayout::LatLong
        }
    }
}

/// Clarberg's equal-area map from the square [0, 1]² to the unit sphere (+z at the centre, −z at
/// the corners).
pub fn equal_area_square_to_sphere(p: Vec2) -> Vec3 {
    let (u, v) = (2.0 * p.x - 1.0, 2.0 * p.y - 1.0);
    let (up, vp) = (u.abs(), v.abs());
    let signed_distance = 1.0 - (up + vp);
    let r = 1.0 - signed_distance.abs();
    let phi = if r == 0.0 { 1.0 } else { (vp - up) / r + 1.0 } * PI / 4.0;
    let z = (1.0 - r * r).copysign(signed_distance);
    let (cos_phi, sin_phi) = (phi.cos().copysign(u), phi.sin().copysign(v));
    let s = r * (2.0 - r * r).max(0.0).sqrt();
    Vec3::new(cos_phi * s, sin_phi * s, z)
}

/// The inverse of [`equal_area_square_to_sphere`].
pub fn equal_area_sphere_to_square(d: Vec3) -> Vec2 {
    let (x, y, z) = (d.x.abs(), d.y.abs(), d.z.abs());
    let r = (1.0 - z).max(0.0).sqrt();
    let (a, b) = (x.max(y), x.min(y));
    let b = if a == 0.0 { 0.0 } else { b / a };
    let mut phi = b.atan() * 2.0 / PI;
    if x < y {
        phi = 1.0 - phi;
    }
    let mut v = phi * r;
    let mut u = r - v;
    if d.z < 0.0 {
        std::mem::swap(&mut u, &mut v);
        u = 1.0 - u;
        v = 1.0 - v;
    }
    Vec2::new((u.copysign(d.x) + 1.0) * 0.5, (v.copysign(d.y) + 1.0) * 0.5)
}

/// One environment map.
#[derive(Clone, Debug)]
pub struct EnvironmentMap {
    image: Arc<Image>,
    layout: MapLayout,
    scale: Vec3,
    light_from_world: Mat3,
    world_from_light: Mat3,
    distribution: Distribution2D,
}

/// Unit light-space direction of map coordinates (x right, y down), and sin θ.
fn direction_of(p: Vec2) -> (Vec3, f32) {
    let (theta, phi) = (p.y * PI, p.x * TAU);
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    (Vec3::new(st * cp, st * sp, ct), st)
}

/// Map coordinates of a unit light-space direction.
fn coordinates_of(d: Vec3) -> Vec2 {
    let phi = d.y.atan2(d.x);
    let phi = if phi < 0.0 { phi + TAU } else { phi };
    Vec2::new(phi / TAU, d.z.clamp(-1.0, 1.0).acos() / PI)
}

impl EnvironmentMap {
    /// A map with radiance `image × scale` in `layout`, oriented by `world_from_light` (a
    /// rotation, or any invertible linear map: directions are renormalised).
    pub fn new(image: Arc<Image>, layout: MapLayout, scale: Vec3, world_from_light: Mat3) -> EnvironmentMap {
        let (w, h) = (image.width as usize, image.height as usize);
        // Sampling density: luminance (× sin θ for lat-long) at each texel's centre. The
        // luminance is a 3×3 box of the texels, so every direction whose bilinear lookup is
        // non-zero has density > 0.
        let mut func = vec![0.0f32; w * h];
        for y in 0..h {
            let sin_theta = match layout {
                MapLayout::LatLong => (PI * (y as f32 + 0.5) / h as f32).sin(),
                MapLayout::EqualArea => 1.0,
            };
            for x in 0..w {
                let mut sum = 0.0;
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let xx = match layout {
                            MapLayout::LatLong => x as i64 + dx,
                            MapLayout::EqualArea => (x as i64 + dx).clamp(0, w as i64 - 1),
                        };
                        sum += luminance(image.texel(xx, (y as i64 + dy).clamp(0, h as i64 - 1)));
                    }
                }
                func[y * w + x] = (sum / 9.0).max(0.0) * sin_theta;
            }
        }
        EnvironmentMap {
            distribution: Distribution2D::new(&func, w),
            image,
            layout,
            scale,
            light_from_world: world_from_light.inverse(),
            world_from_light,
        }
    }

    /// Radiance arriving from world direction `d` (unit): a bilinear lookup, repeating around
    /// the pole axis and clamped at the poles.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let local = (self.light_from_world * d).normalize_or_zero();
        let texel = match self.layout {
            MapLayout::LatLong => self.image.bilinear_latlong(coordinates_of(local)),
            MapLayout::EqualArea => self.image.bilinear_clamped(equal_area_sphere_to_square(local)),
        };
        texel * self.scale
    }

    /// A world direction with density ∝ the map's luminance, and its solid-angle pdf.
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, f32)> {
        let (p, pdf_map) = self.distribution.sample(u);
        if pdf_map <= 0.0 {
            return None;
        }
        let (local, pdf) = match self.layout {
            MapLayout::LatLong => {
                let (local, sin_theta) = direction_of(p);
                if sin_theta <= 0.0 {
                    return None;
                }
                // dω = sin θ dθ dφ = 2π² sin θ dx dy.
                (local, (pdf_map / (2.0 * (PI as f64) * (PI as f64) * sin_theta as f64)) as f32)
            }
            // dω = 4π dx dy.
            MapLayout::EqualArea => (equal_area_square_to_sphere(p), (pdf_map / (4.0 * PI as f64)) as f32),
        };
        Some(((self.world_from_light * local).normalize_or_zero(), pdf))
    }

    /// The solid-angle pdf of [`Self::sample`] for world direction `d`.
    pub fn pdf(&self, d: Vec3) -> f32 {
        let local = (self.light_from_world * d).normalize_or_zero();
        if self.layout == MapLayout::EqualArea {
            return (self.distribution.pdf(equal_area_sphere_to_square(local)) / (4.0 * PI as f64)) as f32;
        }
        let p = coordinates_of(local);
        let sin_theta = (1.0 - local.z * local.z).max(0.0).sqrt();
        if sin_theta <= 0.0 {
            return 0.0;
        }
        (self.distribution.pdf(p) / (2.0 * (PI as f64) * (PI as f64) * sin_theta as f64)) as f32
    }

    /// The map's image (for `info` and fingerprints).
    pub fn image(&self) -> &Image {
        &self.image
    }

    pub fn layout(&self) -> MapLayout {
        self.layout
    }
}

/// A direction drawn from the environment's maps with the radiance there and its pdf.
#[derive(Clone, Copy, Debug)]
pub struct EnvironmentSample {
    pub direction: Vec3,
    /// Radiance from `direction` (constant part included) over the pdf.
    pub weighted_radiance: Vec3,
    pub pdf: f32,
}

/// Everything rays that leave the scene receive: a constant plus lat-long maps.
#[derive(Clone, Debug, Default)]
pub struct Environment {
    /// Sum of the constant `infinite` lights.
    pub constant: Vec3,
    pub maps: Vec<EnvironmentMap>,
}

impl Environment {
    /// A constant environment (today's, without maps).
    pub fn constant(radiance: Vec3) -> Environment {
        Environment { constant: radiance, maps: Vec::new() }
    }

    /// Radiance arriving from world direction `d` (unit). A constant environment returns its
    /// constant without reading `d`.
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        if self.maps.is_empty() {
            return self.constant;
        }
        self.constant + self.maps.iter().map(|m| m.radiance(d)).sum::<Vec3>()
    }

    /// Whether the environment varies with direction (then it is importance-sampled).
    pub fn has_maps(&self) -> bool {
        !self.maps.is_empty()
    }

    /// Samples one map (chosen uniformly by `u.x`, then remapped) with density ∝ luminance;
    /// `None` without maps. The pdf is that of the whole mixture ([`Self::pdf`]).
    pub fn sample(&self, u: Vec2) -> Option<EnvironmentSample> {
        let n = self.maps.len();
        if n == 0 {
            return None;
        }
        let pick = ((u.x * n as f32) as usize).min(n - 1);
        let ux = (u.x * n as f32 - pick as f32).clamp(0.0, 1.0 - f32::EPSILON);
        let (direction, _) = self.maps[pick].sample(Vec2::new(ux, u.y))?;
        let pdf = self.pdf(direction);
        (pdf > 0.0).then(|| EnvironmentSample { direction, weighted_radiance: self.radiance(direction) / pdf, pdf })
    }

    /// Solid-angle pdf of [`Self::sample`] for world direction `d` (0 without maps).
    pub fn pdf(&self, d: Vec3) -> f32 {
        if self.maps.is_empty() {
            return 0.0;
        }
        self.maps.iter().map(|m| m.pdf(d)).sum::<f32>() / self.maps.len() as f32
    }

    /// What identifies the environment in cache-file fingerprints: the constant, then each
    /// map's size, scale and orientation.
    pub fn fingerprint(&self, h: &mut irrgrad_math::fingerprint::Fnv64) {
        h.vec3(self.constant);
        for m in &self.maps {
            h.u64(m.image.width as u64).u64(m.image.height as u64).vec3(m.scale).vec3(m.image.average());
            h.u64(m.layout as u64);
            h.of(&m.world_from_light);
        }
    }
}
