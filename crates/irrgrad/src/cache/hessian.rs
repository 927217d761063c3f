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

/// Each stratum's normalised luminance, (1 − floor)·Y/Ȳ + floor; all 1 where Ȳ ≤ 0 (the purely
/// geometric Hessian).
fn normalised_luminance(s: &GatherSamples) -> Vec<f64> {
    let lum: Vec<f64> = s.radiance.iter().map(|l| (l.x as f64 + l.y as f64 + l.z as f64) / 3.0).collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    if mean > 0.0 && mean.is_finite() {
        lum.iter().map(|y| (1.0 - FLOOR) * y / mean + FLOOR).collect()
    } else {
        vec![1.0; lum.len()]
    }
}

/// Builds the occlusion-aware mesh of a stratified gather; `None` without strata or hits.
/// Vertices and triangle values are computed once per stratum, then the interior edges are
/// walked sector by sector (the order the Hessian sums them in).
fn mesh(s: &GatherSamples) -> Option<Mesh> {
    if !s.is_stratified() || s.len() != s.m * s.n {
        return None;
    }
    let (m, n) = (s.m, s.n);
    let inv = &s.inv_distance;
    let nearest = inv.iter().fold(0.0f32, |a, &b| a.max(b));
    if nearest <= 0.0 || !nearest.is_finite() {
        return None;
    }
    let farthest_hit = inv.iter().filter(|&&v| v > 0.0).fold(f32::INFINITY, |a, &b| a.min(b));
    let far = FAR / farthest_hit as f64;
    let value = normalised_luminance(s);
    let normal = s.normal.as_dvec3();
    // The tables are sector-major (sector k's column of rings j is contiguous), the order the
    // edges are walked in. Vertices relative to P: real (j < M, the hit points, misses far
    // out), then the horizon (j = M).
    let next = |k: usize| if k + 1 == n { 0 } else { k + 1 };
    let mut vertex: Vec<DVec3> = Vec::with_capacity((m + 1) * n);
    for k in 0..n {
        vertex.extend((0..m).map(|j| {
            let i = j * n + k;
            let dist = if inv[i] > 0.0 { 1.0 / inv[i] as f64 } else { far };
            s.direction[i].as_dvec3() * dist
        }));
        let w = s.direction[(m - 1) * n + k].as_dvec3();
        let h = w - normal * w.dot(normal);
        let h = if h.length_squared() > 0.0 {
            h.normalize()
        } else {
            let phi = 2.0 * PI * (k as f64 + 0.5) / n as f64;
            s.frame_s.as_dvec3() * phi.cos() + s.frame_t.as_dvec3() * phi.sin()
        };
        vertex.push(h * far);
    }
    let ring0 = (0..n).map(|k| inv[k] as f64).sum::<f64>();
    let centre = normal * if ring0 > 0.0 { n as f64 / ring0 } else { far };
    // Triangle values: the farthest real vertex's (ties: the first listed).
    let farthest2 = |a: usize, b: usize| if inv[b] < inv[a] { value[b] } else { value[a] };
    let farthest3 = |a: usize, b: usize, c: usize| {
        let best = if inv[b] < inv[a] { b } else { a };
        if inv[c] < inv[best] {
            value[c]
        } else {
            value[best]
        }
    };
    // The zenith cap's triangle of sector k, and the lower (j,k),(j+1,k),(j,k+1) and upper
    // (j+1,k+1),(j,k+1),(j+1,k) triangles of quad (j,k) (the horizon row's: real vertices only).
    let cap: Vec<f64> = (0..n).map(|k| farthest2(k, next(k))).collect();
    let mut lower = Vec::with_capacity(m * n);
    let mut upper = Vec::with_capacity(m * n);
    for k in 0..n {
        for j in 0..m {
            let (i, i1) = (j * n + k, j * n + next(k));
            if j + 1 < m {
                lower.push(farthest3(i, i + n, i1));
                upper.push(farthest3(i1 + n, i1, i + n));
            } else {
                lower.push(farthest2(i, i1));
                upper.push(value[i1]);
            }
        }
    }
    // Interior edges a → b with weight (value of the triangle holding a → b) − (value of the
    // triangle holding b → a); horizon-to-horizon edges are far and dropped.
    let mut edges: Vec<(DVec3, DVec3, f64)> = Vec::with_capacity(3 * m * n + n);
    let mut push = |a: DVec3, b: DVec3, w: f64| {
        if w != 0.0 {
            edges.push((a, b, w));
        }
    };
    for k in 0..n {
        let (km, k1) = ((k + n - 1) % n, next(k));
        let (v, v1) = (&vertex[k * (m + 1)..][..m + 1], &vertex[k1 * (m + 1)..][..m + 1]);
        let (lo, up, up_left) = (&lower[k * m..][..m], &upper[k * m..][..m], &upper[km * m..][..m]);
        push(centre, v[0], cap[k] - cap[km]);
        for j in 0..m {
            let above = if j == 0 { cap[k] } else { up[j - 1] };
            push(v[j], v1[j], above - lo[j]);
            push(v[j], v[j + 1], lo[j] - up_left[j]);
            push(v[j + 1], v1[j], lo[j] - up[j]);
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

#[cfg(test)]
mod tests {
    use super::super::test_support::SplitMix;
    use super::*;
    use irrgrad_math::sampler::Frame;

    /// A tilted frame (s × t = n), so that no test relies on the world axes.
    fn frame() -> Frame {
        Frame::new(Vec3::new(0.3, -0.5, 0.8).normalize())
    }

    /// An M×N stratified gather around `frame` (§1.1), jittered by `rng` (at the strata's
    /// centres without one), seeing `env`: a local direction (coordinates along s, t, n) →
    /// (radiance, 1/r, 0 for a miss). Shaped as a traced gather is (one sample per stratum, all
    /// above the surface).
    fn gather(
        m: usize,
        n: usize,
        frame: &Frame,
        mut rng: Option<&mut SplitMix>,
        env: impl Fn(DVec3) -> (Vec3, f64),
    ) -> GatherSamples {
        let mut s = GatherSamples {
            m,
            n,
            frame_s: frame.s,
            frame_t: frame.t,
            normal: frame.n,
            gather_rays: (m * n) as u64,
            rays_traced: (m * n) as u64,
            ..Default::default()
        };
        for j in 0..m {
            for k in 0..n {
                let (x, y) = match rng.as_deref_mut() {
                    Some(r) => (r.unit_f64(), r.unit_f64()),
                    None => (0.5, 0.5),
                };
                let s2 = (j as f64 + x) / m as f64;
                let phi = 2.0 * PI * (k as f64 + y) / n as f64;
                let local = DVec3::new(s2.sqrt() * phi.cos(), s2.sqrt() * phi.sin(), (1.0 - s2).sqrt());
                let (radiance, inv) = env(local);
                s.radiance.push(radiance);
                s.inv_distance.push(inv as f32);
                s.inv_nearest.push(inv as f32);
                s.direction.push(frame.to_world(local.as_vec3()));
                s.above_fraction.push(1.0);
                s.samples.push(1);
            }
        }
        s
    }

    /// A room around the receiver: the box [−2, 3] × [−1.5, 1] × [0, 1.2] (local coordinates,
    /// the receiver at the origin on its floor), walls coloured by side, a bright window on one
    /// wall and a darker patch on the ceiling.
    fn room(w: DVec3) -> (Vec3, f64) {
        let (lo, hi) = (DVec3::new(-2.0, -1.5, 0.0), DVec3::new(3.0, 1.0, 1.2));
        let mut t = f64::INFINITY;
        let mut side = 0;
        for c in 0..3 {
            if w[c] != 0.0 {
                let tc = if w[c] > 0.0 { hi[c] / w[c] } else { lo[c] / w[c] };
                if tc < t {
                    (t, side) = (tc, 2 * c + (w[c] > 0.0) as usize);
                }
            }
        }
        let hit = w * t;
        let mut radiance = [Vec3::new(0.8, 0.2, 0.2), Vec3::new(0.2, 0.8, 0.2), Vec3::new(0.3, 0.3, 0.9)][side / 2]
            * (0.5 + 0.25 * side as f32);
        if side == 1 && hit.y.abs() < 0.5 && (hit.z - 0.6).abs() < 0.3 {
            radiance = Vec3::splat(12.0); // the window, on the x = 3 wall
        }
        if side == 5 && hit.x < 0.0 && hit.y > 0.0 {
            radiance *= 0.1;
        }
        (radiance, 1.0 / t)
    }

    /// The largest |component| of a Hessian.
    fn size(h: [f64; 3]) -> f64 {
        h.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// A uniform environment has H = 0 exactly, whatever its geometry (every edge has the same
    /// value on both sides and drops out, §3.7), and so does a black one (the values are all 1);
    /// a gather that hit nothing or has no strata has H = 0 too (the environment is at infinity).
    #[test]
    fn uniform_environments_and_gathers_without_hits_have_no_hessian() {
        let f = frame();
        let mut rng = SplitMix(0x4e55_1a4e);
        let depths: Vec<f64> =
            (0..13 * 39).map(|_| if rng.unit_f64() < 0.2 { 0.0 } else { rng.range_f64(0.2, 5.0) }).collect();
        let index = |w: DVec3| {
            // The stratum a centred direction belongs to (the gathers here are centred).
            let s2 = 1.0 - w.z * w.z;
            let phi = w.y.atan2(w.x).rem_euclid(2.0 * PI);
            (s2 * 13.0) as usize * 39 + (phi / (2.0 * PI) * 39.0) as usize
        };
        for radiance in [Vec3::splat(0.7), Vec3::new(0.1, 2.0, 0.3), Vec3::ZERO] {
            let s = gather(13, 39, &f, None, |w| (radiance, depths[index(w)]));
            assert!(s.inv_distance.iter().any(|&v| v > 0.0) && s.inv_distance.contains(&0.0));
            assert_eq!(relative_hessian(&s), [0.0; 3], "radiance {radiance}");
            assert_eq!(relative_hessian_numeric(&s), [0.0; 3], "radiance {radiance}");
        }
        // Only misses: a varying environment at infinity does not change under translation.
        let sky = gather(13, 39, &f, Some(&mut rng), |w| (Vec3::splat((3.0 * w.x).sin() as f32 + 1.5), 0.0));
        assert_eq!(relative_hessian(&sky), [0.0; 3]);
        // No strata (the cosine arm), or strata that do not fill the grid: no Hessian.
        let room_gather = gather(13, 39, &f, None, room);
        assert!(size(relative_hessian(&room_gather)) > 0.0);
        let cosine = GatherSamples { m: 0, ..room_gather.clone() };
        assert_eq!(relative_hessian(&cosine), [0.0; 3]);
        let short = GatherSamples { m: 12, ..room_gather };
        assert_eq!(relative_hessian(&short), [0.0; 3]);
    }

    /// The Hessian is relative to the irradiance: scaling every radiance by a constant leaves
    /// it unchanged (the values are normalised by their mean, §3.7).
    #[test]
    fn the_hessian_is_relative_to_the_irradiance() {
        let f = frame();
        let mut rng = SplitMix(0x4e1a_71fe);
        let base = gather(9, 28, &f, Some(&mut rng), room);
        let h = relative_hessian(&base);
        assert!(size(h) > 0.1, "the room must curve the irradiance: {h:?}");
        for factor in [37.5f32, 1e-3] {
            let mut scaled = base.clone();
            scaled.radiance.iter_mut().for_each(|l| *l *= factor);
            let g = relative_hessian(&scaled);
            for i in 0..3 {
                assert!((g[i] - h[i]).abs() < 1e-6 * size(h), "×{factor}: {g:?} vs {h:?}");
            }
        }
    }

    /// The mesh as first written, every vertex and triangle value recomputed where an edge uses
    /// it: the reference the per-stratum tables of [`mesh`] must reproduce bit for bit.
    fn literal_mesh(s: &GatherSamples) -> Option<Mesh> {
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
        let value = normalised_luminance(s);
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

    /// The mesh from per-stratum tables has the literal construction's edges, in its order and
    /// bit for bit (so the Hessian sums the same terms), on rooms, random depths with misses
    /// and the smallest grids.
    #[test]
    fn the_tabulated_mesh_is_the_literal_one() {
        let f = frame();
        let mut rng = SplitMix(0x007a_b1e5);
        let mut cases = vec![gather(13, 39, &f, None, room), gather(2, 5, &f, Some(&mut rng), room)];
        cases.push(gather(1, 7, &f, Some(&mut rng), room));
        for (m, n) in [(13, 39), (4, 12)] {
            let mut s = gather(m, n, &f, Some(&mut rng), room);
            for i in 0..s.len() {
                let l = rng.unit_f64() as f32;
                s.radiance[i] = Vec3::new(l, (l * 3.0).fract(), 0.5);
                s.inv_distance[i] = if rng.unit_f64() < 0.2 { 0.0 } else { rng.range_f64(0.2, 3.0) as f32 };
            }
            cases.push(s);
        }
        for s in &cases {
            let (new, old) = (mesh(s).unwrap(), literal_mesh(s).unwrap());
            assert_eq!(new.edges.len(), old.edges.len());
            let bits = |&(a, b, w): &(DVec3, DVec3, f64)| [a.x, a.y, a.z, b.x, b.y, b.z, w].map(f64::to_bits);
            assert!(new.edges.iter().map(bits).eq(old.edges.iter().map(bits)));
        }
    }

    /// The exact (jet) derivatives equal second central differences of the same mesh's
    /// irradiance (`relative_hessian_numeric`) to 10⁻³ of the Hessian's size, on a room with a
    /// window, on random depths and radiance with misses, and on the smallest grids (one ring,
    /// where only the horizon row closes the mesh).
    #[test]
    fn exact_hessian_matches_finite_differences_of_the_mesh() {
        let f = frame();
        let mut rng = SplitMix(0xfd_0c7e);
        let mut cases: Vec<(&str, GatherSamples)> = Vec::new();
        cases.push(("room, centred", gather(13, 39, &f, None, room)));
        cases.push(("room, jittered", gather(13, 39, &f, Some(&mut rng), room)));
        let mut noise = SplitMix(0x0015e);
        let random: Vec<(Vec3, f64)> = (0..8 * 25)
            .map(|_| {
                let l = Vec3::new(noise.unit_f64() as f32, noise.unit_f64() as f32, noise.unit_f64() as f32);
                (l, if noise.unit_f64() < 0.2 { 0.0 } else { 1.0 / noise.range_f64(0.5, 5.0) })
            })
            .collect();
        let mut s = gather(8, 25, &f, Some(&mut rng), |_| (Vec3::ZERO, 0.0));
        for (i, (l, inv)) in random.iter().enumerate() {
            (s.radiance[i], s.inv_distance[i], s.inv_nearest[i]) = (*l, *inv as f32, *inv as f32);
        }
        cases.push(("random depths and radiance", s));
        cases.push(("2 × 5", gather(2, 5, &f, Some(&mut rng), room)));
        cases.push(("1 × 7", gather(1, 7, &f, Some(&mut rng), room)));
        for (what, s) in &cases {
            let (exact, numeric) = (relative_hessian(s), relative_hessian_numeric(s));
            assert!(size(numeric) > 1e-3, "{what}: a case without curvature ({numeric:?})");
            for i in 0..3 {
                assert!((exact[i] - numeric[i]).abs() < 1e-3 * size(numeric), "{what}: {exact:?} vs {numeric:?}");
            }
        }
    }

    /// Rotating every gather direction by α about the normal (frame kept) rotates the
    /// environment, so the Hessian's components transform as H′ = R(α) H R(α)ᵀ; a quarter turn
    /// swaps ∂²/∂s² and ∂²/∂t² and negates ∂²/∂s∂t.
    #[test]
    fn rotating_the_gather_about_the_normal_rotates_the_hessian() {
        let f = frame();
        let mut rng = SplitMix(0x0020_7a7e);
        let base = gather(13, 39, &f, Some(&mut rng), room);
        let [a, b, c] = relative_hessian(&base);
        let n = f.n.as_dvec3();
        for alpha in [0.5 * PI, 0.3, 2.0, -1.1] {
            let (sin, cos) = f64::sin_cos(alpha);
            let mut turned = base.clone();
            for w in turned.direction.iter_mut() {
                let v = w.as_dvec3();
                *w = (v * cos + n.cross(v) * sin + n * n.dot(v) * (1.0 - cos)).as_vec3();
            }
            let got = relative_hessian(&turned);
            // R H Rᵀ with R = [[cos, −sin], [sin, cos]] in (s, t) components.
            let expected = [
                cos * cos * a - 2.0 * sin * cos * b + sin * sin * c,
                sin * cos * (a - c) + (cos * cos - sin * sin) * b,
                sin * sin * a + 2.0 * sin * cos * b + cos * cos * c,
            ];
            for i in 0..3 {
                assert!((got[i] - expected[i]).abs() < 1e-4 * size(expected), "α {alpha}: {got:?} vs {expected:?}");
            }
        }
    }

    /// A black half-plane awning at height d over the sky (covering local x > c) against the
    /// closed form: the sky's irradiance is E(x) = π/2 (1 − g), g = (x − c)/√((x − c)² + d²), so
    /// E″ = (π/2)·3(x − c)d²/((x − c)² + d²)^{5/2}; the relative Hessian of the normalised values
    /// (§3.7) is 0.99·E″/(π Ȳ) along s and 0 otherwise. With 64 × 201 strata it is within 5 %,
    /// on the dark side (convex) and on the lit side (concave); what remains is the mesh's
    /// (the silhouette moves by up to a stratum): a 16 × 50 gather is at least twice as far off.
    /// H·d² does not depend on d, and the ellipse is elongated along the awning's edge with
    /// minor radius √(2/|H_ss|).
    #[test]
    fn a_half_plane_awning_matches_the_closed_form() {
        let f = frame();
        // (H, closed-form H_ss) for an M×N gather.
        let awning = |m: usize, n: usize, c: f64, d: f64| {
            let mut rng = SplitMix(0xa3_17);
            let s = gather(m, n, &f, Some(&mut rng), |w| {
                let t = d / w.z;
                if t * w.x > c {
                    (Vec3::ZERO, 1.0 / t)
                } else {
                    (Vec3::ONE, 0.0)
                }
            });
            let mean = s.radiance.iter().map(|l| l.x as f64).sum::<f64>() / s.len() as f64;
            let q = c * c + d * d;
            let e2 = 0.5 * PI * 3.0 * (-c) * d * d / q.powf(2.5);
            (relative_hessian(&s), 0.99 * e2 / (PI * mean))
        };
        for c_over_d in [-0.5f64, 0.5, -1.0] {
            let mut scaled = Vec::new();
            for d in [0.5f64, 1.0, 2.0] {
                let (h, expected) = awning(64, 201, c_over_d * d, d);
                let what = format!("c/d {c_over_d}, d {d}: H {h:?}, closed form H_ss {expected}");
                let error = (h[0] - expected).abs();
                assert!(error < 0.05 * expected.abs(), "{what}");
                assert!(h[1].abs() < 0.05 * expected.abs() && h[2].abs() < 0.05 * expected.abs(), "{what}");
                if c_over_d < 0.0 && d == 1.0 {
                    let (coarse, _) = awning(16, 50, c_over_d, d);
                    assert!((coarse[0] - expected).abs() > 2.0 * error, "{what}: 16 × 50 gives {coarse:?}");
                }
                let e = ellipse(h, f.s, f.t);
                assert!(e.axis.dot(f.t).abs() > 0.999, "{what}: major axis {} not along the edge", e.axis);
                let minor = (2.0 / h[0].abs()).sqrt() as f32;
                assert!((e.minor - minor).abs() < 0.01 * minor && e.major > 4.0 * e.minor, "{what}: {e:?}");
                scaled.push(h.map(|v| v * d * d));
            }
            for h in &scaled[1..] {
                for i in 0..3 {
                    assert!((h[i] - scaled[0][i]).abs() < 1e-4 * size(scaled[0]), "H·d² varies: {scaled:?}");
                }
            }
        }
    }

    /// `ellipse` of a diagonal Hessian diag(a, b) (§3.7: ρ_k = √(2/|λ_k|), the major axis the
    /// eigenvector of the smaller |λ|): axes along s and t, radii √(2/|a|) and √(2/|b|), so
    /// ρ_major/ρ_minor = √(max(|a|, |b|)/min(|a|, |b|)); signs do not matter.
    #[test]
    fn the_ellipse_of_a_diagonal_hessian_lies_along_the_frame() {
        let f = frame();
        for (h, axis, major, minor) in [
            ([8.0, 0.0, 2.0], f.t, 1.0f32, 0.5f32),
            ([2.0, 0.0, 8.0], f.s, 1.0, 0.5),
            ([-8.0, 0.0, 2.0], f.t, 1.0, 0.5),
            ([0.5, 0.0, -0.02], f.t, 10.0, 2.0),
            ([-0.02, 0.0, -0.5], f.s, 10.0, 2.0),
        ] {
            let e = ellipse(h, f.s, f.t);
            assert!(e.axis.dot(axis).abs() > 1.0 - 1e-6, "{h:?}: axis {} not {axis}", e.axis);
            assert!((e.major - major).abs() < 1e-6 * major && (e.minor - minor).abs() < 1e-6 * minor, "{h:?}: {e:?}");
        }
    }

    /// For random symmetric Hessians (any signs, eigenvalue ratios up to 10⁶) the ellipse's axis
    /// is a unit tangent eigenvector of the smaller |λ|, ρ_major = √(2/min|λ|) ≥ ρ_minor =
    /// √(2/max|λ|), and dividing H by k² multiplies both radii by k (scale invariance, §3.7).
    #[test]
    fn the_ellipse_axes_are_the_hessians_eigenvectors() {
        let mut rng = SplitMix(0xe11_1953);
        for _ in 0..1000 {
            let normal = Vec3::new(
                rng.range_f64(-1.0, 1.0) as f32,
                rng.range_f64(-1.0, 1.0) as f32,
                rng.range_f64(-1.0, 1.0) as f32,
            );
            let f = Frame::new(normal.normalize_or(Vec3::Z));
            let sign = |r: &mut SplitMix| if r.unit_f64() < 0.5 { -1.0 } else { 1.0 };
            let l1 = sign(&mut rng) * 10f64.powf(rng.range_f64(-3.0, 3.0));
            let l2 = sign(&mut rng) * 10f64.powf(rng.range_f64(-3.0, 3.0));
            let beta = rng.range_f64(0.0, PI);
            let (sn, cs) = beta.sin_cos();
            // H = R diag(l1, l2) Rᵀ, eigenvector (cos β, sin β) for l1.
            let h = [cs * cs * l1 + sn * sn * l2, sn * cs * (l1 - l2), sn * sn * l1 + cs * cs * l2];
            let e = ellipse(h, f.s, f.t);
            let (small, large) = if l1.abs() <= l2.abs() { (l1, l2) } else { (l2, l1) };
            let what = format!("λ {l1} {l2}, β {beta}: {e:?}");
            assert!((e.axis.length() - 1.0).abs() < 1e-5 && e.axis.dot(f.n).abs() < 1e-5, "{what}");
            assert!(e.major >= e.minor, "{what}");
            let (major, minor) = ((2.0 / small.abs()).sqrt(), (2.0 / large.abs()).sqrt());
            assert!((e.major as f64 - major).abs() < 1e-5 * major, "{what}: major {major}");
            assert!((e.minor as f64 - minor).abs() < 1e-5 * minor, "{what}: minor {minor}");
            // H·axis = λ_small·axis in (s, t) components.
            let (u, v) = (e.axis.dot(f.s) as f64, e.axis.dot(f.t) as f64);
            let residual =
                ((h[0] * u + h[1] * v - small * u).powi(2) + (h[1] * u + h[2] * v - small * v).powi(2)).sqrt();
            assert!(residual < 1e-5 * large.abs(), "{what}: residual {residual}");
            let k = 3.0f64;
            let e3 = ellipse(h.map(|x| x / (k * k)), f.s, f.t);
            assert!((e3.major / e.major - 3.0).abs() < 1e-5 && (e3.minor / e.minor - 3.0).abs() < 1e-5, "{what}");
        }
    }

    /// Degenerate Hessians: H = 0 gives unbounded radii (and a unit tangent axis); a rank-one
    /// H = diag(a, 0) is unbounded along t with ρ_minor = √(2/a); equal |λ| (isotropic or a
    /// saddle) give a circle.
    #[test]
    fn the_ellipse_of_a_flat_or_isotropic_hessian() {
        let f = frame();
        let e = ellipse([0.0; 3], f.s, f.t);
        assert!(e.major == f32::INFINITY && e.minor == f32::INFINITY, "{e:?}");
        assert!((e.axis.length() - 1.0).abs() < 1e-6 && e.axis.dot(f.n).abs() < 1e-6, "{e:?}");
        let e = ellipse([3.0, 0.0, 0.0], f.s, f.t);
        assert!(e.major == f32::INFINITY && (e.minor - (2.0f32 / 3.0).sqrt()).abs() < 1e-6, "{e:?}");
        assert!(e.axis.dot(f.t).abs() > 1.0 - 1e-6, "{e:?}");
        for h in [[2.0, 0.0, 2.0], [2.0, 0.0, -2.0], [0.0, 2.0, 0.0]] {
            let e = ellipse(h, f.s, f.t);
            assert!((e.major - 1.0).abs() < 1e-6 && (e.minor - 1.0).abs() < 1e-6, "{h:?}: {e:?}");
        }
    }

    /// The per-axis gradient limit (§3.7 step 1, §3.2.2) is min over channels of E_c/|∇E_c·dir|,
    /// checked by hand; a channel that is black or does not change along `dir` sets no limit.
    #[test]
    fn the_axis_gradient_limit_is_the_tightest_channel_along_the_axis() {
        let e = Vec3::new(1.0, 2.0, 4.0);
        let g = [Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.0, -4.0, 0.0), Vec3::new(1.0, 1.0, 0.0)];
        // Along x: 1/0.5 = 2 (red), green does not change, 4/1 = 4 (blue).
        assert!((axis_gradient_limit(e, &g, Vec3::X) - 2.0).abs() < 1e-6);
        // Along y: green 2/|−4| = 0.5 (the sign does not matter), blue 4.
        assert!((axis_gradient_limit(e, &g, Vec3::Y) - 0.5).abs() < 1e-6);
        // Along (x + y)/√2: red 2√2, green 2/(4/√2) = 1/√2, blue 4/(2/√2) = 2√2.
        let d = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert!((axis_gradient_limit(e, &g, d) - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        // Across every gradient: no limit.
        assert_eq!(axis_gradient_limit(e, &g, Vec3::Z), f32::INFINITY);
        // A black green channel does not limit: along y only blue remains.
        let dark = Vec3::new(1.0, 0.0, 4.0);
        assert!((axis_gradient_limit(dark, &g, Vec3::Y) - 4.0).abs() < 1e-6);
        assert_eq!(axis_gradient_limit(e, &[Vec3::ZERO; 3], Vec3::X), f32::INFINITY);
    }
}
