//! Scattering models beyond Lambert: mirror, smooth dielectric, rough conductor and plastic
//! (a Lambertian base plus a microfacet coat). Derivations are in `docs/materials.md`.
//!
//! The diffuse albedo is not stored here: it is [`crate::world::SurfaceHit::reflectance`]
//! (evaluated at the hit, e.g. from a texture), passed in as `kd`. A [`Bsdf`] is small and
//! `Copy` so a hit carries its own.
//!
//! Microfacets: the Trowbridge–Reitz (GGX) distribution with Smith's masking (Walter, Marschner,
//! Li & Torrance 2007, "Microfacet models for refraction through rough surfaces"), sampled by
//! its distribution of visible normals (Heitz 2018, "Sampling the GGX distribution of visible
//! normals"); parameters and roughness remapping as in pbrt-v3/v4 (Pharr, Jakob & Humphreys,
//! "Physically Based Rendering", 3rd ed. §8.4, 4th ed. §9.6). Every direction is in the world;
//! internally the shading frame has the normal as +z.
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::Frame;
use std::f32::consts::{FRAC_1_PI, PI};

/// Below this GGX α a surface is treated as perfectly smooth (a delta lobe), as pbrt-v4 does.
pub const SMOOTH_ALPHA: f32 = 1e-3;

/// A surface's scattering apart from its diffuse albedo.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Bsdf {
    /// Lambertian: ρ/π with ρ = the hit's reflectance.
    #[default]
    Diffuse,
    /// A perfect mirror reflecting `reflectance` (pbrt's `mirror` `Kr`; no Fresnel term).
    Mirror { reflectance: Vec3 },
    /// A smooth dielectric interface (glass): Fresnel reflection and Snell refraction. `eta` is
    /// the index of the side the normal points away from over that of the viewer's side;
    /// `reflect` and `transmit` scale the two lobes (pbrt-v3 glass `Kr`, `Kt`; 1 for clear glass).
    Dielectric { eta: f32, reflect: Vec3, transmit: Vec3 },
    /// A conductor with complex index `eta + i k` and GGX roughness `alpha` (smooth below
    /// [`SMOOTH_ALPHA`]).
    Conductor { eta: Vec3, k: Vec3, alpha: Vec2 },
    /// pbrt-v3 `plastic`: Lambertian `kd` plus a GGX coat `specular` × dielectric Fresnel of
    /// index `eta` (smooth below [`SMOOTH_ALPHA`]). The two lobes are added, as in pbrt-v3.
    Plastic { specular: Vec3, alpha: Vec2, eta: f32 },
}

/// One sampled direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Unit incident direction (towards where the light comes from).
    pub wi: Vec3,
    /// f · |cos θ_i| / pdf: what the incident radiance is multiplied by.
    pub weight: Vec3,
    /// Solid-angle pdf of `wi` under [`Bsdf::sample`] (for a delta lobe: the probability of
    /// choosing it, the lobe's "pdf" being a Dirac).
    pub pdf: f32,
    /// Whether `wi` came from a delta lobe (then `eval` and `pdf` do not contain it).
    pub delta: bool,
}

/// Unpolarised Fresnel reflectance of a dielectric interface (Fresnel equations; pbrt-v3 §8.2.1).
/// `cos_i` is the cosine to the normal on the incident side; `eta` = n_transmitted / n_incident.
fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0; // total internal reflection
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_parallel = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perpendicular = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parallel * r_parallel + r_perpendicular * r_perpendicular)
}

/// Unpolarised Fresnel reflectance of a conductor of complex index η + iκ from a dielectric of
/// index 1, per channel (pbrt-v3 §8.2.1, `FrConductor`; derivation in `docs/materials.md`).
fn fresnel_conductor(cos_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    let c = cos_i.clamp(0.0, 1.0);
    let (cos2, sin2) = (c * c, 1.0 - c * c);
    let (eta2, k2) = (eta * eta, k * k);
    let t0 = eta2 - k2 - Vec3::splat(sin2);
    let a2_plus_b2 = (t0 * t0 + 4.0 * eta2 * k2).max(Vec3::ZERO).powf(0.5);
    let t1 = a2_plus_b2 + Vec3::splat(cos2);
    let a = (0.5 * (a2_plus_b2 + t0)).max(Vec3::ZERO).powf(0.5);
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = cos2 * a2_plus_b2 + Vec3::splat(sin2 * sin2);
    let t4 = t2 * sin2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    (0.5 * (rp + rs)).clamp(Vec3::ZERO, Vec3::ONE)
}

/// pbrt-v3's `TrowbridgeReitzDistribution::RoughnessToAlpha`: a polynomial in ln(roughness) that
/// maps the user's roughness to α (used by v3 materials with `remaproughness` true).
pub fn roughness_to_alpha_v3(roughness: f32) -> f32 {
    let x = roughness.max(1e-3).ln();
    1.62142 + 0.819955 * x + 0.1734 * x * x + 0.0171201 * x * x * x + 0.000640711 * x * x * x * x
}

/// Trowbridge–Reitz (GGX) microfacet distribution with Smith masking (Walter et al. 2007).
#[derive(Clone, Copy, Debug)]
struct Ggx {
    pub alpha: Vec2,
}

impl Ggx {
    /// D(m): microfacet normal density (per projected area), Walter et al. 2007 eq. 33,
    /// anisotropic form (`docs/materials.md` §GGX).
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let (ax, ay) = (self.alpha.x, self.alpha.y);
        let e = (m.x / ax) * (m.x / ax) + (m.y / ay) * (m.y / ay) + m.z * m.z;
        1.0 / (PI * ax * ay * e * e)
    }

    /// Smith's Λ(w) for GGX: (√(1 + α²tan²θ) − 1) / 2 (Walter et al. 2007 eq. 34 rewritten).
    pub fn lambda(&self, w: Vec3) -> f32 {
        let z2 = w.z * w.z;
        if z2 == 0.0 {
            return f32::INFINITY;
        }
        let a2_tan2 = (self.alpha.x * self.alpha.x * w.x * w.x + self.alpha.y * self.alpha.y * w.y * w.y) / z2;
        0.5 * ((1.0 + a2_tan2).sqrt() - 1.0)
    }

    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing G(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)).
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Density of visible normals D_wo(m) = G1(wo) max(0, wo·m) D(m) / cos θ_o (Heitz 2018 eq. 1).
    pub fn visible_d(&self, wo: Vec3, m: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo) * wo.dot(m).max(0.0) * self.d(m) / wo.z
    }

    /// A microfacet normal drawn from the visible normals seen from `wo` (`wo.z > 0`), by
    /// Heitz 2018's construction: stretch, sample the projected disk, unstretch.
    pub fn sample_visible(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let v = Vec3::new(self.alpha.x * wo.x, self.alpha.y * wo.y, wo.z).normalize();
        let len2 = v.x * v.x + v.y * v.y;
        let t1 = if len2 > 0.0 { Vec3::new(-v.y, v.x, 0.0) / len2.sqrt() } else { Vec3::X };
        let t2 = v.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + v.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let nh = t1 * p1 + t2 * p2 + v * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(self.alpha.x * nh.x, self.alpha.y * nh.y, nh.z.max(1e-6)).normalize()
    }

    /// pdf of the reflected direction wi = reflect(wo, m) with m from [`Ggx::sample_visible`]:
    /// D_wo(m) / (4 |wo·m|) (the reflection Jacobian, Walter et al. 2007 eq. 14).
    pub fn reflection_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let m = (wo + wi).normalize_or_zero();
        if m == Vec3::ZERO || wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.visible_d(wo, m) / (4.0 * wo.dot(m).abs())
    }
}

fn reflect(w: Vec3, m: Vec3) -> Vec3 {
    2.0 * w.dot(m) * m - w
}

fn luminance(c: Vec3) -> f32 {
    (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z).max(0.0)
}

fn to_local(f: &Frame, v: Vec3) -> Vec3 {
    Vec3::new(v.dot(f.s), v.dot(f.t), v.dot(f.n))
}

fn cosine_pdf(wi: Vec3) -> f32 {
    wi.z.max(0.0) * FRAC_1_PI
}

impl Bsdf {
    /// Clear glass of relative index `eta`.
    pub fn glass(eta: f32) -> Bsdf {
        Bsdf::Dielectric { eta, reflect: Vec3::ONE, transmit: Vec3::ONE }
    }

    /// Lambertian, the model every surface had before this module.
    pub fn is_diffuse(&self) -> bool {
        matches!(self, Bsdf::Diffuse)
    }

    /// Whether every lobe is a delta (mirror, smooth glass, smooth conductor): light sampling
    /// cannot help there, so paths follow the sampled direction only.
    pub fn is_delta(&self) -> bool {
        match self {
            Bsdf::Diffuse | Bsdf::Plastic { .. } => false,
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => true,
            Bsdf::Conductor { alpha, .. } => alpha.max_element() < SMOOTH_ALPHA,
        }
    }

    /// Probability of choosing the coat (not the diffuse base) when sampling plastic.
    fn coat_probability(specular: Vec3, kd: Vec3) -> f32 {
        let (s, d) = (luminance(specular), luminance(kd));
        if s + d > 0.0 {
            s / (s + d)
        } else {
            0.0
        }
    }

    /// f(wo, wi) of the non-delta lobes, diffuse base (`kd`) included; `n` is the shading normal
    /// on the viewer's side. Delta lobes are not in it (they are reached by [`Bsdf::sample`] only).
    pub fn eval(&self, kd: Vec3, n: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        let f = Frame::new(n);
        let (wo, wi) = (to_local(&f, wo), to_local(&f, wi));
        self.eval_local(kd, wo, wi)
    }

    fn eval_local(&self, kd: Vec3, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        match *self {
            Bsdf::Diffuse => kd * FRAC_1_PI,
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => Vec3::ZERO,
            Bsdf::Conductor { eta, k, alpha } => {
                if alpha.max_element() < SMOOTH_ALPHA {
                    return Vec3::ZERO;
                }
                let ggx = Ggx { alpha };
                let m = (wo + wi).normalize();
                let fr = fresnel_conductor(wo.dot(m), eta, k);
                fr * (ggx.d(m) * ggx.g(wo, wi) / (4.0 * wo.z * wi.z))
            }
            Bsdf::Plastic { specular, alpha, eta } => {
                let diffuse = kd * FRAC_1_PI;
                if alpha.max_element() < SMOOTH_ALPHA {
                    return diffuse;
                }
                let ggx = Ggx { alpha };
                let m = (wo + wi).normalize();
                let fr = fresnel_dielectric(wo.dot(m), eta);
                diffuse + specular * (fr * ggx.d(m) * ggx.g(wo, wi) / (4.0 * wo.z * wi.z))
            }
        }
    }

    /// Solid-angle pdf of [`Bsdf::sample`] choosing `wi` by a non-delta lobe.
    pub fn pdf(&self, kd: Vec3, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        let f = Frame::new(n);
        let (wo, wi) = (to_local(&f, wo), to_local(&f, wi));
        self.pdf_local(kd, wo, wi)
    }

    fn pdf_local(&self, kd: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        match *self {
            Bsdf::Diffuse => cosine_pdf(wi),
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => 0.0,
            Bsdf::Conductor { alpha, .. } if alpha.max_element() < SMOOTH_ALPHA => 0.0,
            Bsdf::Conductor { alpha, .. } => Ggx { alpha }.reflection_pdf(wo, wi),
            Bsdf::Plastic { specular, alpha, .. } => {
                let pc = Self::coat_probability(specular, kd);
                let coat = if alpha.max_element() < SMOOTH_ALPHA { 0.0 } else { Ggx { alpha }.reflection_pdf(wo, wi) };
                pc * coat + (1.0 - pc) * cosine_pdf(wi)
            }
        }
    }

    /// Samples an incident direction for outgoing `wo` (towards the viewer) with the lobe
    /// choice `u_lobe` and the direction pair `u`. `None` when nothing is scattered.
    pub fn sample(&self, kd: Vec3, n: Vec3, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let f = Frame::new(n);
        let wo_l = to_local(&f, wo);
        let s = self.sample_local(kd, wo_l, u_lobe, u)?;
        let wi = f.to_world(s.wi);
        Some(BsdfSample { wi, ..s })
    }

    fn sample_local(&self, kd: Vec3, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let delta = |wi: Vec3, weight: Vec3, pdf: f32| Some(BsdfSample { wi, weight, pdf, delta: true });
        let mirror = Vec3::new(-wo.x, -wo.y, wo.z);
        match *self {
            Bsdf::Diffuse => {
                let wi = irrgrad_math::sampler::cosine_hemisphere(u);
                (wi.z > 0.0 && kd != Vec3::ZERO).then(|| BsdfSample {
                    wi,
                    weight: kd,
                    pdf: cosine_pdf(wi),
                    delta: false,
                })
            }
            Bsdf::Mirror { reflectance } => delta(mirror, reflectance, 1.0),
            Bsdf::Dielectric { eta, reflect, transmit } => {
                // Reflect with probability F, else refract (Snell): weights Kr F/F and
                // Kt (1−F)/(1−F), the refracted one scaled by 1/η² for radiance (pbrt-v3 §8.2;
                // docs/materials.md).
                let fr = fresnel_dielectric(wo.z, eta);
                if u_lobe < fr {
                    return delta(mirror, reflect, fr);
                }
                let cos_t = (1.0 - (1.0 - wo.z * wo.z) / (eta * eta)).max(0.0).sqrt();
                let wi = Vec3::new(-wo.x / eta, -wo.y / eta, -cos_t);
                delta(wi.normalize(), transmit / (eta * eta), 1.0 - fr)
            }
            Bsdf::Conductor { eta, k, alpha } => {
                if alpha.max_element() < SMOOTH_ALPHA {
                    return delta(mirror, fresnel_conductor(wo.z, eta, k), 1.0);
                }
                let ggx = Ggx { alpha };
                let m = ggx.sample_visible(wo, u);
                let wi = reflect(wo, m);
                if wi.z <= 0.0 {
                    return None;
                }
                // f cos θ_i / pdf = F G / G1(wo) (Heitz 2018 §2).
                let weight = fresnel_conductor(wo.dot(m), eta, k) * (ggx.g(wo, wi) / ggx.g1(wo));
                Some(BsdfSample { wi, weight, pdf: ggx.reflection_pdf(wo, wi), delta: false })
            }
            Bsdf::Plastic { specular, alpha, eta } => {
                let pc = Self::coat_probability(specular, kd);
                let smooth = alpha.max_element() < SMOOTH_ALPHA;
                if u_lobe < pc {
                    if smooth {
                        let fr = fresnel_dielectric(wo.z, eta);
                        return delta(mirror, specular * (fr / pc), pc);
                    }
                    let m = Ggx { alpha }.sample_visible(wo, u);
                    let wi = reflect(wo, m);
                    return self.weighted(kd, wo, wi);
                }
                let wi = irrgrad_math::sampler::cosine_hemisphere(u);
                if smooth {
                    let pdf = (1.0 - pc) * cosine_pdf(wi);
                    return (pdf > 0.0).then(|| BsdfSample { wi, weight: kd / (1.0 - pc), pdf, delta: false });
                }
                self.weighted(kd, wo, wi)
            }
        }
    }

    /// A sample of a mixture of lobes: the full f · cos / pdf (one-sample MIS over lobes).
    fn weighted(&self, kd: Vec3, wo: Vec3, wi: Vec3) -> Option<BsdfSample> {
        let pdf = self.pdf_local(kd, wo, wi);
        if wi.z <= 0.0 || pdf <= 0.0 {
            return None;
        }
        let weight = self.eval_local(kd, wo, wi) * (wi.z / pdf);
        Some(BsdfSample { wi, weight, pdf, delta: false })
    }
}

impl irrgrad_math::fingerprint::Fingerprint for Bsdf {
    fn fingerprint(&self, h: &mut irrgrad_math::fingerprint::Fnv64) {
        match *self {
            Bsdf::Diffuse => h.u64(0),
            Bsdf::Mirror { reflectance } => h.u64(1).of(&reflectance),
            Bsdf::Dielectric { eta, reflect, transmit } => h.u64(2).of(&eta).of(&reflect).of(&transmit),
            Bsdf::Conductor { eta, k, alpha } => h.u64(3).of(&eta).of(&k).of(&alpha),
            Bsdf::Plastic { specular, alpha, eta } => h.u64(4).of(&specular).of(&alpha).of(&eta),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irrgrad_math::sampler::Stream;

    /// ∫ f cos dωi estimated by sampling, and the same by uniform hemisphere sampling of eval.
    fn albedos(b: &Bsdf, kd: Vec3, wo: Vec3, n: u64) -> (Vec3, Vec3) {
        let mut sampled = Vec3::ZERO;
        let mut uniform = Vec3::ZERO;
        for i in 0..n {
            let mut s = Stream::new(7, i);
            if let Some(x) = b.sample(kd, Vec3::Z, wo, s.next(), s.next2()) {
                sampled += x.weight;
            }
            let wi = uniform_hemisphere(s.next2());
            uniform += b.eval(kd, Vec3::Z, wo, wi) * wi.z * 2.0 * PI;
        }
        (sampled / n as f32, uniform / n as f32)
    }

    fn uniform_hemisphere(u: Vec2) -> Vec3 {
        let r = (1.0 - u.x * u.x).max(0.0).sqrt();
        Vec3::new(r * (2.0 * PI * u.y).cos(), r * (2.0 * PI * u.y).sin(), u.x)
    }

    fn directions() -> [Vec3; 3] {
        [Vec3::Z, Vec3::new(0.5, 0.1, 0.7).normalize(), Vec3::new(0.9, -0.2, 0.15).normalize()]
    }

    /// Furnace test: under uniform unit illumination the reflected radiance (the sampled
    /// albedo) is at most 1 for every material, and for the non-delta ones it equals the
    /// uniform-sampling estimate of ∫ f cos (so sample, pdf and eval agree).
    #[test]
    fn furnace_energy_at_most_one_and_sampling_matches_eval() {
        let copper = (Vec3::new(0.2, 0.924, 1.102), Vec3::new(3.912, 2.452, 2.142));
        let cases = [
            (Bsdf::Diffuse, Vec3::splat(0.8)),
            (Bsdf::Conductor { eta: copper.0, k: copper.1, alpha: Vec2::splat(0.3) }, Vec3::ZERO),
            (Bsdf::Conductor { eta: copper.0, k: copper.1, alpha: Vec2::new(0.05, 0.5) }, Vec3::ZERO),
            (Bsdf::Plastic { specular: Vec3::splat(0.25), alpha: Vec2::splat(0.2), eta: 1.5 }, Vec3::splat(0.25)),
            (Bsdf::Plastic { specular: Vec3::splat(0.5), alpha: Vec2::splat(0.6), eta: 1.5 }, Vec3::splat(0.5)),
        ];
        for (b, kd) in cases {
            for wo in directions() {
                let (sampled, uniform) = albedos(&b, kd, wo, 200_000);
                assert!(sampled.max_element() <= 1.0 + 1e-3, "{b:?} {wo}: albedo {sampled}");
                let tol = 0.02 * sampled.max_element().max(0.05);
                assert!((sampled - uniform).abs().max_element() <= tol, "{b:?} {wo}: {sampled} vs {uniform}");
            }
        }
    }

    /// White furnace for the lossless ones: a mirror with R = 1, a smooth dielectric (reflected
    /// plus transmitted flux, the 1/η² radiance scale undone) and a conductor with κ → ∞.
    #[test]
    fn white_furnace_lossless_materials() {
        let n = 20_000;
        for wo in directions() {
            let mut mirror = 0.0;
            let mut glass = [0.0f64; 2];
            let mut conductor = 0.0;
            let mut rough = 0.0;
            let huge = Bsdf::Conductor { eta: Vec3::ONE, k: Vec3::splat(100.0), alpha: Vec2::ZERO };
            let huge_rough = Bsdf::Conductor { eta: Vec3::ONE, k: Vec3::splat(100.0), alpha: Vec2::splat(0.2) };
            for i in 0..n {
                let mut s = Stream::new(11, i);
                let (ul, u) = (s.next(), s.next2());
                let m = Bsdf::Mirror { reflectance: Vec3::ONE }.sample(Vec3::ZERO, Vec3::Z, wo, ul, u).unwrap();
                mirror += m.weight.x as f64;
                for (j, eta) in [1.5f32, 1.0 / 1.5].into_iter().enumerate() {
                    let g = Bsdf::glass(eta).sample(Vec3::ZERO, Vec3::Z, wo, ul, u).unwrap();
                    let flux = if g.wi.z < 0.0 { g.weight.x * eta * eta } else { g.weight.x };
                    glass[j] += flux as f64;
                }
                conductor += huge.sample(Vec3::ZERO, Vec3::Z, wo, ul, u).unwrap().weight.x as f64;
                rough += huge_rough.sample(Vec3::ZERO, Vec3::Z, wo, ul, u).map_or(0.0, |x| x.weight.x) as f64;
            }
            let n = n as f64;
            assert!((mirror / n - 1.0).abs() < 1e-6);
            for g in glass {
                assert!((g / n - 1.0).abs() < 1e-5, "{wo}: glass {}", g / n);
            }
            assert!((conductor / n - 1.0).abs() < 3e-3, "{}", conductor / n);
            // Single-scattering GGX loses energy: at normal incidence the facets steeper than 45°
            // (mass α²/(1 + α²) ≈ 4 % for α = 0.2) reflect below the horizon; more at grazing
            // angles (docs/materials.md).
            let floor = if wo.z > 0.5 { 0.93 } else { 0.8 };
            assert!(rough / n > floor && rough / n <= 1.0 + 1e-3, "{wo}: rough conductor {}", rough / n);
        }
    }

    /// Snell's law and the Fresnel equations at a known index: the refracted direction obeys
    /// sin θ_t = sin θ_i / η, and the reflection probability equals the analytic F.
    #[test]
    fn glass_refracts_by_snell_with_fresnel_weights() {
        let eta = 1.5f32;
        let theta_i = 40f32.to_radians();
        let wo = Vec3::new(theta_i.sin(), 0.0, theta_i.cos());
        // Fresnel at 40° for η = 1.5, from the Fresnel equations by hand.
        let (ci, ct) = (theta_i.cos(), (1.0 - (theta_i.sin() / eta).powi(2)).sqrt());
        let rs = ((ci - eta * ct) / (ci + eta * ct)).powi(2);
        let rp = ((eta * ci - ct) / (eta * ci + ct)).powi(2);
        let f = 0.5 * (rs + rp);
        assert!((fresnel_dielectric(ci, eta) - f).abs() < 1e-6);
        assert!((f - 0.0465).abs() < 2e-3, "F(40°) = {f}");
        let b = Bsdf::glass(eta);
        let t = b.sample(Vec3::ZERO, Vec3::Z, wo, f + 0.01, Vec2::ZERO).unwrap();
        assert!(t.delta && t.wi.z < 0.0);
        let sin_t = (t.wi.x * t.wi.x + t.wi.y * t.wi.y).sqrt();
        assert!((sin_t - theta_i.sin() / eta).abs() < 1e-6, "sin θt = {sin_t}");
        assert!(t.wi.x < 0.0, "the refracted ray continues across the normal");
        assert!((t.pdf - (1.0 - f)).abs() < 1e-6 && (t.weight.x - 1.0 / (eta * eta)).abs() < 1e-6);
        let r = b.sample(Vec3::ZERO, Vec3::Z, wo, f - 0.01, Vec2::ZERO).unwrap();
        assert!((r.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6 && (r.pdf - f).abs() < 1e-6);
        // Total internal reflection from inside beyond the critical angle (41.8°).
        let wo_in = Vec3::new(50f32.to_radians().sin(), 0.0, 50f32.to_radians().cos());
        let tir = Bsdf::glass(1.0 / eta).sample(Vec3::ZERO, Vec3::Z, wo_in, 0.999, Vec2::ZERO).unwrap();
        assert!(tir.wi.z > 0.0 && tir.pdf == 1.0);
    }

    /// The VNDF sampler draws microfacet normals with density D_wo(m): the mean of a test
    /// function under sampling equals its integral against `visible_d`, which integrates to 1,
    /// and D itself is normalised (∫ D cos θ_m dm = 1).
    #[test]
    fn ggx_visible_normal_sampling_matches_its_pdf() {
        for alpha in [Vec2::splat(0.1), Vec2::splat(0.5), Vec2::new(0.2, 0.7)] {
            let ggx = Ggx { alpha };
            for wo in directions() {
                let h = |m: Vec3| m.x * m.x + 0.5 * m.y + m.z * m.z * m.z;
                let n = 400_000;
                let (mut sampled, mut integral, mut mass, mut d_norm) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
                for i in 0..n {
                    let mut s = Stream::new(21, i);
                    sampled += h(ggx.sample_visible(wo, s.next2())) as f64;
                    // Uniform hemisphere over m: pdf 1/(2π).
                    let m = uniform_hemisphere(s.next2());
                    let dv = ggx.visible_d(wo, m) as f64 * 2.0 * PI as f64;
                    integral += h(m) as f64 * dv;
                    mass += dv;
                    d_norm += ggx.d(m) as f64 * m.z as f64 * 2.0 * PI as f64;
                }
                let n = n as f64;
                let tol = if alpha.min_element() < 0.2 { 0.05 } else { 0.01 };
                assert!((mass / n - 1.0).abs() < tol, "{alpha} {wo}: ∫D_wo = {}", mass / n);
                assert!((d_norm / n - 1.0).abs() < tol, "{alpha}: ∫D cos = {}", d_norm / n);
                assert!((sampled / n - integral / n).abs() < tol, "{alpha} {wo}: {} vs {}", sampled / n, integral / n);
            }
        }
    }

    #[test]
    fn sampling_weight_matches_eval_over_pdf() {
        let wo = Vec3::new(0.5, 0.1, 0.7).normalize();
        for b in [
            Bsdf::Conductor { eta: Vec3::splat(0.2), k: Vec3::splat(3.0), alpha: Vec2::new(0.3, 0.3) },
            Bsdf::Plastic { specular: Vec3::splat(0.25), alpha: Vec2::splat(0.2), eta: 1.5 },
        ] {
            let kd = Vec3::splat(0.25);
            for i in 0..200 {
                let mut s = Stream::new(3, i);
                let Some(x) = b.sample(kd, Vec3::Z, wo, s.next(), s.next2()) else { continue };
                let f = b.eval(kd, Vec3::Z, wo, x.wi);
                let pdf = b.pdf(kd, Vec3::Z, wo, x.wi);
                assert!((pdf - x.pdf).abs() <= 1e-3 * pdf.max(1.0), "{b:?}: pdf {pdf} vs {}", x.pdf);
                let expect = f * x.wi.z / pdf;
                assert!((expect - x.weight).abs().max_element() <= 2e-3 * expect.max_element().max(1.0));
            }
        }
    }
}
