//! Irradiance, Ward & Heckbert gradients and record distances from one gather (§1.2, §1.3,
//! §2.2, §2.3, §3.2.2). Gradients are per RGB channel and in world space: element c of a
//! `[Vec3; 3]` is the gradient vector of channel c.
//! Sections (§) refer to `docs/irradiance-caching.md`.
use super::gather::GatherSamples;
use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// E = π/(MN) Σ L_jk for strata, π/N Σ L for cosine-weighted rays (§1.2). Summed in index order.
pub fn irradiance(s: &GatherSamples) -> Vec3 {
    if s.is_empty() {
        return Vec3::ZERO;
    }
    let sum = s.radiance.iter().fold(glam::DVec3::ZERO, |a, l| a + l.as_dvec3());
    (sum * (std::f64::consts::PI / s.len() as f64)).as_vec3()
}

/// F(s) = asin √s − √(s(1−s)): the antiderivative of tan θ in s = sin²θ.
fn tan_antiderivative(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s.sqrt().asin() - (s * (1.0 - s)).sqrt()
}

/// Mean of tan θ over ring j, sin²θ uniform in [j/M, (j+1)/M]: M·(F((j+1)/M) − F(j/M)).
pub fn ring_mean_tangent(j: usize, m: usize) -> f32 {
    let mf = m as f64;
    (mf * (tan_antiderivative((j + 1) as f64 / mf) - tan_antiderivative(j as f64 / mf))) as f32
}

/// Rotational gradient, frame-free form (§2.2): ∇_r E = π/(MN) Σ L_jk (n × ω_jk)/(n·ω_jk),
/// contracted with n_i × n at lookup. `tan θ = |n × ω|/(n·ω)` of the jittered direction is
/// replaced by its mean over the ring (exact for radiance constant across the stratum): the
/// per-ray 1/(n·ω) has infinite variance in the horizon ring, its ring mean is bounded.
/// The direction n × ω/|n × ω| is the ray's own, so no tangent frame (and no handedness) enters.
pub fn rotational_gradient(s: &GatherSamples) -> [Vec3; 3] {
    rotational_gradient_with(s, false)
}

/// [`rotational_gradient`] with `per_ray_tangent` = use the ray's own tan θ (the literal
/// frame-free estimator; kept for tests and comparisons).
pub fn rotational_gradient_with(s: &GatherSamples, per_ray_tangent: bool) -> [Vec3; 3] {
    let mut g = [Vec3::ZERO; 3];
    if !s.is_stratified() {
        return g;
    }
    let (m, n) = (s.m, s.n);
    let nrm = s.normal;
    for j in 0..m {
        let tj = ring_mean_tangent(j, m);
        for k in 0..n {
            let i = j * n + k;
            let w = s.direction[i];
            let c = nrm.cross(w);
            let weight = if per_ray_tangent {
                let cos = nrm.dot(w);
                if cos <= 0.0 {
                    continue;
                }
                c / cos
            } else {
                let len = c.length();
                if len <= 0.0 {
                    continue;
                }
                c * (tj / len)
            };
            let l = s.radiance[i];
            g[0] += weight * l.x;
            g[1] += weight * l.y;
            g[2] += weight * l.z;
        }
    }
    let scale = PI / (m * n) as f32;
    g.map(|v| v * scale)
}

/// Translational gradient, Ward & Heckbert (§2.3, §7.1):
/// ∇_t E = Σ_k [ u_k (2π/N) Σ_{j=1}^{M−1} sin θ_{j−} cos² θ_{j−} / min(r_jk, r_{j−1,k}) (L_jk − L_{j−1,k})
///             + v_{k−} Σ_{j=0}^{M−1} (sin θ_{j+} − sin θ_{j−}) / min(r_jk, r_{j,k−1}) (L_jk − L_{j,k−1}) ]
/// with u_k at the sector centre, v_{k−} = direction of increasing φ at the sector start
/// (φ_{k−} + π/2), k − 1 taken mod N, the ring sum from j = 1, and u, v built from the same
/// frame (s × t = n) that generated the directions. 1/min(r, r') = max(1/r, 1/r').
/// L_jk is the stratum's mean radiance, 1/r_jk the nearest hit among its samples (§1.4). An
/// edge of a stratum with samples below the geometric surface is skipped: that region of the
/// hemisphere is fixed by the surface and does not slide when P moves (§1.1).
pub fn translational_gradient(s: &GatherSamples) -> [Vec3; 3] {
    let mut g = [Vec3::ZERO; 3];
    if !s.is_stratified() {
        return g;
    }
    let (m, n) = (s.m, s.n);
    let (t, b) = (s.frame_s, s.frame_t);
    let (mf, nf) = (m as f32, n as f32);
    // Per ring j: sin θ_{j−}·cos² θ_{j−} and sin θ_{j+} − sin θ_{j−} (the same products as
    // written per stratum, computed once).
    let rings: Vec<(f32, f32)> = (0..m)
        .map(|j| {
            let sin_lo = (j as f32 / mf).sqrt();
            let sin_hi = ((j + 1) as f32 / mf).sqrt();
            let cos2_lo = 1.0 - j as f32 / mf;
            (sin_lo * cos2_lo, sin_hi - sin_lo)
        })
        .collect();
    let touches: Vec<bool> = (0..m * n).map(|i| s.touches_surface(i)).collect();
    let (radiance, inv_nearest) = (&s.radiance[..m * n], &s.inv_nearest[..m * n]);
    for k in 0..n {
        let km = (k + n - 1) % n;
        let phi_c = TAU * (k as f32 + 0.5) / nf;
        let phi_s = TAU * k as f32 / nf;
        let uk = t * phi_c.cos() + b * phi_c.sin();
        let vkm = -t * phi_s.sin() + b * phi_s.cos();
        let (mut a0, mut a1) = (Vec3::ZERO, Vec3::ZERO);
        for (j, &(polar, azimuthal)) in rings.iter().enumerate() {
            let i = j * n + k;
            if touches[i] {
                continue;
            }
            if j >= 1 && !touches[i - n] {
                let i_prev = i - n;
                let inv = inv_nearest[i].max(inv_nearest[i_prev]);
                a0 += (radiance[i] - radiance[i_prev]) * (polar * inv);
            }
            let i_left = j * n + km;
            if touches[i_left] {
                continue;
            }
            let inv = inv_nearest[i].max(inv_nearest[i_left]);
            a1 += (radiance[i] - radiance[i_left]) * (azimuthal * inv);
        }
        let a0 = a0 * (TAU / nf);
        for c in 0..3 {
            g[c] += uk * a0[c] + vkm * a1[c];
        }
    }
    g
}

/// R = Σ f_jk / Σ f_jk/r_jk (Ward 1988), f_jk the stratum's fraction above the geometric
/// surface (1 without shading normals: R = #strata/Σ 1/r_jk); ∞ if every ray missed (§1.3). A
/// below-surface sample is not a miss: it says nothing about the distance to the surroundings,
/// so it is left out of both sums (§1.1).
pub fn harmonic_mean_distance(s: &GatherSamples) -> f32 {
    let (mut sum, mut above) = (0.0f32, 0.0f32);
    for (i, inv) in s.inv_distance.iter().enumerate() {
        let f = s.above(i);
        sum += if f == 1.0 { *inv } else { f * inv };
        above += f;
    }
    if sum > 0.0 {
        above / sum
    } else {
        f32::INFINITY
    }
}

/// Minimum hit distance over rays more than 10° above the tangent plane (cos θ > 0.173; §1.3).
pub fn restricted_min_distance(s: &GatherSamples) -> f32 {
    let mut max_inv = 0.0f32;
    for (w, inv) in s.direction.iter().zip(&s.inv_distance) {
        if w.dot(s.normal) > 0.173 {
            max_inv = max_inv.max(*inv);
        }
    }
    if max_inv > 0.0 {
        1.0 / max_inv
    } else {
        f32::INFINITY
    }
}

/// Gradient limit R ≤ min_c E_c/|∇_t E_c| (§3.2.2); ∞ where no channel has a gradient.
pub fn gradient_limit(e: Vec3, grad_t: &[Vec3; 3]) -> f32 {
    let mut r = f32::INFINITY;
    for c in 0..3 {
        let len = grad_t[c].length();
        if len > 0.0 && e[c] > 0.0 {
            r = r.min(e[c] / len);
        }
    }
    r
}
