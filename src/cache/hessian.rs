//! Hessian-based error control (Schwarzhaupt, Jensen & Jarosz 2012; §3.7): the relative
//! irradiance Hessian in the record's tangent plane, estimated from the gather's hit points, and
//! the elliptical record radii derived from it.
//!
//! The gather's hit points are joined into a triangle mesh over the stratum grid (ring j, sector
//! k), closed by a virtual vertex over the zenith and virtual vertices far out on the horizon.
//! Each triangle carries the radiance of its farthest real vertex (occlusion-aware: a triangle
//! spanning a depth step shows what lies behind the step). The irradiance of that environment
//! at `P + x` follows from Lambert's polygon formula, summed over the mesh's interior edges with
//! the difference of the values on their two sides (uniform regions drop out); its second
//! derivatives in `x`, exact per edge, give the 2×2 Hessian. Values are luminances normalised by their
//! mean, plus a small constant floor (so black occluders still count), hence a relative Hessian.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::gather::GatherSamples;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// Share of the normalised radiance that is a constant floor, so that a black occluder still
/// has a (geometric) Hessian (the paper's robustness to black occluders; Radiance uses 0.01).
const FLOOR: f64 = 0.01;
/// Finite-difference step as a fraction of the nearest hit distance.
const STEP: f64 = 0.01;
/// Misses and horizon vertices sit this many times farther than the farthest hit.
const FAR: f64 = 1e3;

/// The gather's mesh as weighted interior edges (vertices relative to P), with the frame.
struct Mesh {
    edges: Vec<(DVec3, DVec3, f64)>,
    normal: DVec3,
    s: DVec3,
    t: DVec3,
    /// 1/(nearest hit distance).
    nearest_inv: f64,
}

/// The relative Hessian H/E in the gather's frame: (∂²/∂s², ∂²/∂s∂t, ∂²/∂t²), units 1/length².
/// Zero for unstratified gathers and for gathers with no hit. Each edge term's second
/// derivatives are exact (propagated through the formula; the edge's cross product is linear
/// and its dot product quadratic in the offset).
pub fn relative_hessian(s: &GatherSamples) -> [f64; 3] {
    let Some(mesh) = mesh(s) else { return [0.0; 3] };
    let (u, n) = ([mesh.s, mesh.t], mesh.normal);
    let mut h = [0.0f64; 3];
    for &(a, b, w) in &mesh.edges {
        let c0 = a.cross(b);
        let e = b - a;
        let ci = [e.cross(u[0]), e.cross(u[1])];
        // |c|² and a·b as second-order jets in the offset x = x₁ s + x₂ t.
        let q = Jet { v: c0.dot(c0), g: [2.0 * c0.dot(ci[0]), 2.0 * c0.dot(ci[1])], h: [0.0; 3] }.with_h([
            2.0 * ci[0].dot(ci[0]),
            2.0 * ci[0].dot(ci[1]),
            2.0 * ci[1].dot(ci[1]),
        ]);
        if q.v <= 0.0 {
            continue;
        }
        let ab = a + b;
        let p = Jet { v: a.dot(b), g: [-u[0].dot(ab), -u[1].dot(ab)], h: [2.0, 0.0, 2.0] };
        let nc = Jet { v: n.dot(c0), g: [n.dot(ci[0]), n.dot(ci[1])], h: [0.0; 3] };
        let len = q.sqrt();
        let term = Jet::atan2(len, p).mul(nc.mul(len.recip()));
        for (acc, d) in h.iter_mut().zip(term.h) {
            *acc += w * d;
        }
    }
    h.map(|v| 0.5 * v / PI)
}

/// A value with its gradient and Hessian in two variables (h = [∂₁₁, ∂₁₂, ∂₂₂]).
#[derive(Clone, Copy, Debug)]
struct Jet {
    v: f64,
    g: [f64; 2],
    h: [f64; 3],
}

impl Jet {
    fn with_h(self, h: [f64; 3]) -> Jet {
        Jet { h, ..self }
    }
    /// f(self) from f, f′, f″ at self.v.
    fn chain(self, f: f64, d1: f64, d2: f64) -> Jet {
        let [g1, g2] = self.g;
        Jet {
            v: f,
            g: [d1 * g1, d1 * g2],
            h: [d1 * self.h[0] + d2 * g1 * g1, d1 * self.h[1] + d2 * g1 * g2, d1 * self.h[2] + d2 * g2 * g2],
        }
    }
    fn sqrt(self) -> Jet {
        let r = self.v.sqrt();
        self.chain(r, 0.5 / r, -0.25 / (r * self.v))
    }
    fn recip(self) -> Jet {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }
    fn mul(self, o: Jet) -> Jet {
        let (a, b) = (self, o);
        Jet {
            v: a.v * b.v,
            g: [a.g[0] * b.v + a.v * b.g[0], a.g[1] * b.v + a.v * b.g[1]],
            h: [
                a.h[0] * b.v + 2.0 * a.g[0] * b.g[0] + a.v * b.h[0],
                a.h[1] * b.v + a.g[0] * b.g[1] + a.g[1] * b.g[0] + a.v * b.h[1],
                a.h[2] * b.v + 2.0 * a.g[1] * b.g[1] + a.v * b.h[2],
            ],
        }
    }
    /// atan2(y, x) with θ_y = x/r², θ_x = −y/r², θ_yy = −2xy/r⁴ = −θ_xx, θ_xy = (y² − x²)/r⁴.
    fn atan2(y: Jet, x: Jet) -> Jet {
        let r2 = x.v * x.v + y.v * y.v;
        let (ty, tx) = (x.v / r2, -y.v / r2);
        let r4 = r2 * r2;
        let (tyy, txy) = (-2.0 * x.v * y.v / r4, (y.v * y.v - x.v * x.v) / r4);
        let txx = -tyy;
        let gi = |i: usize| ty * y.g[i] + tx * x.g[i];
        let hij = |k: usize, i: usize, j: usize| {
            ty * y.h[k]
                + tx * x.h[k]
                + tyy * y.g[i] * y.g[j]
                + txx * x.g[i] * x.g[j]
                + txy * (x.g[i] * y.g[j] + y.g[i] * x.g[j])
        };
        Jet { v: y.v.atan2(x.v), g: [gi(0), gi(1)], h: [hij(0, 0, 0), hij(1, 0, 1), hij(2, 1, 1)] }
    }
}

/// Builds the occlusion-aware mesh of a stratified gather; `None` without strata or hits.
fn mesh(s: &GatherSamples) -> Option<Mesh> {
    if !s.is_stratified() || s.len() != s.m * s.n {
        return None;
    }
    let (m, n) = (s.m, s.n);
    let nearest = s.inv_distance.iter().fold(0.0f32, |a, &b| a.max(b));
    if nearest <= 0.0 || !nearest.is_finite() {
        return None;
    }
    let farthest_hit = s.inv_distance.iter().filter(|&&v| v > 0.0).fold(f32::INFINITY, |a, &b| a.min(b));
    let far = FAR / farthest_hit as f64;
    let dist = |i: usize| if s.inv_distance[i] > 0.0 { 1.0 / s.inv_distance[i] as f64 } else { far };
    // Normalised luminance: (1 − floor)·Y/Ȳ + floor; Ȳ ≤ 0 → the purely geometric Hessian.
    let lum: Vec<f64> = s.radiance.iter().map(|l| (l.x as f64 + l.y as f64 + l.z as f64) / 3.0).collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let value: Vec<f64> = if mean > 0.0 && mean.is_finite() {
        lum.iter().map(|y| (1.0 - FLOOR) * y / mean + FLOOR).collect()
    } else {
        vec![1.0; lum.len()]
    };
    let idx = |j: usize, k: usize| j * n + k % n;
    // Vertices relative to P: real (j < M), horizon (j = M), zenith centre.
    let real = |j: usize, k: usize| s.direction[idx(j, k)].as_dvec3() * dist(idx(j, k));
    let normal = s.normal.as_dvec3();
    let horizon = |k: usize| {
        let w = s.direction[idx(m - 1, k)].as_dvec3();
        let h = w - normal * w.dot(normal);
        let h = if h.length_squared() > 0.0 {
            h.normalize()
        } else {
            let phi = 2.0 * PI * (k as f64 + 0.5) / n as f64;
            s.frame_s.as_dvec3() * phi.cos() + s.frame_t.as_dvec3() * phi.sin()
        };
        h * far
    };
    let ring0 = (0..n).map(|k| s.inv_distance[k] as f64).sum::<f64>();
    let centre = normal * if ring0 > 0.0 { n as f64 / ring0 } else { far };
    let vertex = |j: usize, k: usize| if j < m { real(j, k) } else { horizon(k % n) };
    // Triangle values: the farthest real vertex's (ties: the first).
    let farthest = |ids: &[usize]| {
        let mut best = ids[0];
        for &i in &ids[1..] {
            if s.inv_distance[i] < s.inv_distance[best] {
                best = i;
            }
        }
        value[best]
    };
    let cap = |k: usize| farthest(&[idx(0, k), idx(0, k + 1)]);
    // Lower (j,k),(j+1,k),(j,k+1) and upper (j+1,k+1),(j,k+1),(j+1,k) triangles of quad (j,k).
    let lower = |j: usize, k: usize| {
        if j + 1 < m {
            farthest(&[idx(j, k), idx(j + 1, k), idx(j, k + 1)])
        } else {
            farthest(&[idx(j, k), idx(j, k + 1)])
        }
    };
    let upper = |j: usize, k: usize| {
        if j + 1 < m {
            farthest(&[idx(j + 1, k + 1), idx(j, k + 1), idx(j + 1, k)])
        } else {
            value[idx(j, k + 1)]
        }
    };
    // Interior edges a → b with weight (value of the triangle holding a → b) − (value of the
    // triangle holding b → a); horizon-to-horizon edges are far and dropped.
    let mut edges: Vec<(DVec3, DVec3, f64)> = Vec::with_capacity(3 * m * n + n);
    let mut push = |a: DVec3, b: DVec3, w: f64| {
        if w != 0.0 {
            edges.push((a, b, w));
        }
    };
    for k in 0..n {
        let km = (k + n - 1) % n;
        push(centre, real(0, k), cap(k) - cap(km));
        for j in 0..m {
            let above = if j == 0 { cap(k) } else { upper(j - 1, k) };
            push(real(j, k), real(j, k + 1), above - lower(j, k));
            push(real(j, k), vertex(j + 1, k), lower(j, k) - upper(j, km));
            push(vertex(j + 1, k), real(j, k + 1), lower(j, k) - upper(j, k));
        }
    }
    Some(Mesh { edges, normal, s: s.frame_s.as_dvec3(), t: s.frame_t.as_dvec3(), nearest_inv: nearest as f64 })
}

/// [`relative_hessian`] by second central differences of the mesh's irradiance (Lambert's
/// formula, ½ Σ_e Θ_e n·Γ_e weighted, relative to π) along s, t and (s + t)/√2: the check of
/// the exact derivatives.
pub fn relative_hessian_numeric(s: &GatherSamples) -> [f64; 3] {
    let Some(mesh) = mesh(s) else { return [0.0; 3] };
    let irradiance = |x: DVec3| {
        let mut sum = 0.0;
        for &(a, b, w) in &mesh.edges {
            let (a, b) = (a - x, b - x);
            let c = a.cross(b);
            let len = c.length();
            if len > 0.0 {
                sum += w * len.atan2(a.dot(b)) * mesh.normal.dot(c) / len;
            }
        }
        0.5 * sum / PI
    };
    let h = STEP / mesh.nearest_inv;
    let (ds, dt) = (mesh.s * h, mesh.t * h);
    let dd = (ds + dt) * std::f64::consts::FRAC_1_SQRT_2;
    let f0 = irradiance(DVec3::ZERO);
    let second = |d: DVec3| (irradiance(d) - 2.0 * f0 + irradiance(-d)) / (h * h);
    let (hss, htt, hdd) = (second(ds), second(dt), second(dd));
    [hss, hdd - 0.5 * (hss + htt), htt]
}

/// An elliptical validity region in the tangent plane (before the error threshold scales it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    /// Unit major-axis direction, tangent to the record's normal.
    pub axis: Vec3,
    /// Radii ρ along the major and minor axes (ρ_major ≥ ρ_minor; ∞ where the Hessian vanishes).
    pub major: f32,
    pub minor: f32,
}

/// Radii ρ_k = √(2/|λ_k|) from the eigenvalues λ_k of the 2×2 relative Hessian `h` (in the
/// frame `s`, `t`): a record is valid out to a·ρ_k along eigenvector k, where the second-order
/// relative error ½|λ_k|(a ρ_k)² of first-order extrapolation equals a² (§3.7). The major axis
/// is the eigenvector of the smaller |λ|.
pub fn ellipse(h: [f64; 3], s: Vec3, t: Vec3) -> Ellipse {
    let [a, b, c] = h;
    let mean = 0.5 * (a + c);
    let dif = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = ((mean + dif).abs(), (mean - dif).abs());
    // Eigenvector of mean + dif at angle θ = ½ atan2(2b, a − c); the other is θ + π/2.
    let theta = 0.5 * (2.0 * b).atan2(a - c);
    let (e1, e2) = (s * theta.cos() as f32 + t * theta.sin() as f32, -s * theta.sin() as f32 + t * theta.cos() as f32);
    let rho = |l: f64| if l > 0.0 && l.is_finite() { (2.0 / l).sqrt() as f32 } else { f32::INFINITY };
    let (axis, lmajor, lminor) = if l1 <= l2 { (e1, l1, l2) } else { (e2, l2, l1) };
    Ellipse { axis: axis.normalize_or_zero(), major: rho(lmajor), minor: rho(lminor) }
}

/// Per-axis gradient limit: ρ along unit `dir` ≤ min_c E_c/|∇_t E_c · dir| (§3.2.2, per axis as
/// in Radiance's ambcomp.c); ∞ where no channel changes along `dir`.
pub fn axis_gradient_limit(e: Vec3, grad_t: &[Vec3; 3], dir: Vec3) -> f32 {
    let mut r = f32::INFINITY;
    for c in 0..3 {
        let g = grad_t[c].dot(dir).abs();
        if g > 0.0 && e[c] > 0.0 {
            r = r.min(e[c] / g);
        }
    }
    r
}
