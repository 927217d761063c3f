//! A handful of analytic spheres traced by irrgrad itself rather than by Embree. Embree keeps a
//! BVH per primitive type and every ray traverses each one: in a scene of triangles and one
//! sphere (the write-up room) the sphere's BVH doubled Embree's instructions a ray (941 against
//! 476, docs/results/2026-12-24-lookup-runs.md). Up to [`FEW_SPHERES`] spheres, testing each
//! one costs less than that second traversal (the break-even measured there lies between 8 and
//! 16). Meshes are always Embree's.
use crate::embree::{GeomId, Ray};
use glam::Vec3;

/// Top-level spheres up to which the world tests them itself (more go to Embree's BVH).
pub const FEW_SPHERES: usize = 8;

/// One sphere and the top-level geometry id its hits report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
    pub geom: GeomId,
}

impl Sphere {
    /// The first t in [tnear, tfar] where `ray` meets the sphere (entering, or leaving from
    /// inside), `None` if none. Solved in f64 with the cancellation-free form of the quadratic
    /// (q = −(b + sign(b)·√disc), roots q/a and c/q; pbrt-v4's `Sphere::BasicIntersect` does
    /// the same in interval arithmetic).
    fn hit(&self, ray: &Ray, tfar: f32) -> Option<f32> {
        let o = (ray.origin - self.center).as_dvec3();
        let d = ray.direction.as_dvec3();
        let r = self.radius as f64;
        let (a, b, c) = (d.dot(d), o.dot(d), o.dot(o) - r * r);
        // From outside (c > 0) heading away (b > 0) both roots are negative (their product
        // c/a > 0, their sum −2b/a < 0): no hit at t ≥ 0, without the square root and divisions.
        if c > 0.0 && b > 0.0 && ray.tnear >= 0.0 {
            return None;
        }
        let disc = b * b - a * c;
        if disc < 0.0 || a <= 0.0 {
            return None;
        }
        let q = -(b + b.signum() * disc.sqrt());
        let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
        let (t0, t1) = (t0.min(t1), t0.max(t1));
        let (tnear, tfar) = (ray.tnear as f64, tfar as f64);
        [t0, t1].into_iter().find(|t| *t >= tnear && *t <= tfar).map(|t| t as f32)
    }

    /// The unnormalised outward normal at `p` on the sphere (Embree's `Ng` for a sphere).
    pub fn normal_at(&self, p: Vec3) -> Vec3 {
        p - self.center
    }
}

/// The spheres the world tests itself.
#[derive(Clone, Debug, Default)]
pub struct FewSpheres {
    spheres: Vec<Sphere>,
}

impl FewSpheres {
    pub fn new(spheres: Vec<Sphere>) -> FewSpheres {
        FewSpheres { spheres }
    }

    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty()
    }

    /// The closest sphere `ray` meets in [tnear, `tfar`], with its t.
    pub fn closest(&self, ray: &Ray, tfar: f32) -> Option<(f32, &Sphere)> {
        let mut best = None;
        let mut tfar = tfar;
        for s in &self.spheres {
            if let Some(t) = s.hit(ray, tfar) {
                (tfar, best) = (t, Some((t, s)));
            }
        }
        best
    }

    /// Whether a sphere lies on `ray` in [tnear, tfar].
    pub fn occludes(&self, ray: &Ray) -> bool {
        self.spheres.iter().any(|s| s.hit(ray, ray.tfar).is_some())
    }

    /// `bounds` grown to hold every sphere.
    pub fn grow(&self, bounds: (Vec3, Vec3)) -> (Vec3, Vec3) {
        self.spheres.iter().fold(bounds, |(lo, hi), s| {
            (lo.min(s.center - Vec3::splat(s.radius)), hi.max(s.center + Vec3::splat(s.radius)))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_meets_the_near_side_from_outside_and_the_far_side_from_inside() {
        let s = Sphere { center: Vec3::new(0.0, 0.0, 5.0), radius: 1.0, geom: 3 };
        let few = FewSpheres::new(vec![s]);
        let outside = Ray::new(Vec3::ZERO, Vec3::Z);
        let (t, hit) = few.closest(&outside, f32::INFINITY).unwrap();
        assert!((t - 4.0).abs() < 1e-6 && hit.geom == 3, "{t}");
        // A direction that is not unit: t in its units.
        let (t, _) = few.closest(&Ray::new(Vec3::ZERO, Vec3::new(0.0, 0.0, 2.0)), f32::INFINITY).unwrap();
        assert!((t - 2.0).abs() < 1e-6, "{t}");
        let inside = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::X);
        assert!((few.closest(&inside, f32::INFINITY).unwrap().0 - 1.0).abs() < 1e-6);
        // tfar before the sphere, a miss beside it, a sphere behind the origin.
        assert!(few.closest(&outside, 3.9).is_none());
        assert!(!few.occludes(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 3.9)));
        assert!(few.occludes(&Ray::segment(Vec3::ZERO, Vec3::Z, 0.0, 4.1)));
        assert!(few.closest(&Ray::new(Vec3::new(1.01, 0.0, 0.0), Vec3::Z), f32::INFINITY).is_none());
        assert!(few.closest(&Ray::new(Vec3::ZERO, -Vec3::Z), f32::INFINITY).is_none());
        assert_eq!(few.grow((Vec3::ZERO, Vec3::ZERO)), (Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 6.0)));
    }

    #[test]
    fn hits_agree_with_embrees_own_spheres() {
        use crate::embree::{BuildQuality, Coherence, Device, SceneBuilder};
        let spheres =
            [(Vec3::new(0.3, -0.2, 2.0), 0.7), (Vec3::new(-1.5, 0.5, 4.0), 1.2), (Vec3::new(0.0, 3.0, 1.0), 0.2)];
        let device = Device::new("").unwrap();
        let mut b = SceneBuilder::new(&device, BuildQuality::High).unwrap();
        let points: Vec<glam::Vec4> = spheres.iter().map(|(c, r)| c.extend(*r)).collect();
        b.add_spheres(&points).unwrap();
        let scene = b.commit().unwrap();
        let few = FewSpheres::new(spheres.iter().map(|&(center, radius)| Sphere { center, radius, geom: 0 }).collect());
        let (mut hits, mut inside) = (0, 0);
        for k in 0..4000u32 {
            // Origins outside and inside the spheres, directions spread over the sphere.
            let (a, b) = (k as f32 * 0.618_034, k as f32 * 0.414_214);
            let origin =
                if k % 3 == 0 { spheres[k as usize % 3].0 } else { Vec3::new(a.fract() - 0.5, b.fract() - 0.5, 0.0) };
            let z = 1.0 - 2.0 * (k as f32 * 0.754_877).fract();
            let phi = k as f32 * 2.399_963;
            let w = Vec3::new((1.0 - z * z).sqrt() * phi.cos(), (1.0 - z * z).sqrt() * phi.sin(), z);
            let ray = Ray::segment(origin, w, 0.0, if k % 7 == 0 { 1.5 } else { f32::INFINITY });
            let ours = few.closest(&ray, ray.tfar).map(|(t, _)| t);
            let embree = scene.intersect(&ray, Coherence::Incoherent).map(|h| h.t);
            match (ours, embree) {
                (Some(a), Some(b)) => {
                    assert!((a - b).abs() <= 1e-4 * b.max(1.0), "t {a} against Embree's {b} for {ray:?}");
                    hits += 1;
                    inside += (k % 3 == 0) as u32;
                }
                (a, b) => assert_eq!(a, b, "{ray:?}"),
            }
            assert_eq!(few.occludes(&ray), scene.occluded(&ray, Coherence::Incoherent), "{ray:?}");
        }
        assert!(hits > 1000 && inside > 500, "the rays should hit from outside and inside ({hits}, {inside})");
    }

    #[test]
    fn the_closest_of_several_spheres_and_a_grazing_ray_far_out() {
        let few = FewSpheres::new(vec![
            Sphere { center: Vec3::new(0.0, 0.0, 10.0), radius: 1.0, geom: 0 },
            Sphere { center: Vec3::new(0.0, 0.0, 4.0), radius: 0.5, geom: 1 },
        ]);
        let (t, s) = few.closest(&Ray::new(Vec3::ZERO, Vec3::Z), f32::INFINITY).unwrap();
        assert_eq!((s.geom, t), (1, 3.5));
        // Far from the origin the roots keep their precision (no cancellation in q).
        let far = Sphere { center: Vec3::new(0.0, 0.0, 1.0e4), radius: 0.25, geom: 2 };
        let t = far.hit(&Ray::new(Vec3::new(0.1, 0.0, 0.0), Vec3::Z), f32::INFINITY).unwrap();
        let exact = 1.0e4 - (0.25f64 * 0.25 - 0.01).sqrt();
        assert!((t as f64 - exact).abs() < 1e-3, "{t} against {exact}");
    }
}
