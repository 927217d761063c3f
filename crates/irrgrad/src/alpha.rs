//! Alpha cut-outs (docs/rendering.md, "Alpha cut-outs"): a masked mesh's hits pass through
//! where its alpha says the surface is not there, for every ray (camera, bounce, gather and
//! shadow rays alike), so a leaf's quad shows and shadows only its leaf. Embree asks the mask
//! of each candidate hit during traversal ([`crate::embree::HitFilter`]) and goes on past the
//! refused ones.
//!
//! pbrt-v2 and v3 pass a ray where α is exactly 0 (a bilinear lookup is 0 only inside an
//! all-zero region). pbrt-v4 keeps a hit with probability α: a fractional α lets that share of
//! the rays through, decided by a number hashed from the ray itself, as pbrt-v4 does, so a ray
//! meets the same surfaces whichever thread traces it; Mitsuba's `mask` BSDF does the same with
//! its opacity. glTF's MASK keeps a hit where α reaches the material's cutoff
//! ([`AlphaRule::keeps`]).
use crate::embree::HitFilter;
use crate::scene::{triangle_uv, AlphaMask, AlphaRule, TriangleMesh};
use crate::texture::Texture;
use glam::{Vec2, Vec3};
use irrgrad_math::sampler::hash3;

/// A triangle mesh's alpha as Embree's hit filter: the mesh's triangles and surface
/// coordinates (copied: Embree holds the filter, the world the mesh) and the mask.
#[derive(Debug)]
pub struct AlphaCutout {
    indices: Vec<[u32; 3]>,
    /// Per-vertex surface coordinates; without them pbrt's default (0,0), (1,0), (1,1) per
    /// triangle.
    uvs: Option<Vec<Vec2>>,
    alpha: Texture,
    rule: AlphaRule,
}

impl AlphaCutout {
    /// The filter of `mask` on `mesh`; `None` where it keeps every hit (an α that is constant
    /// and, under its rule, never lets a ray through).
    pub fn new(mask: &AlphaMask, mesh: &TriangleMesh) -> Option<AlphaCutout> {
        if mask.keeps_everything() {
            return None;
        }
        Some(AlphaCutout {
            indices: mesh.indices.clone(),
            uvs: mesh.uvs.clone(),
            alpha: mask.texture.clone(),
            rule: mask.rule,
        })
    }

    /// α at barycentric (`u`, `v`) of triangle `prim` (1 for a triangle the mesh does not have).
    pub fn alpha_at(&self, prim: u32, u: f32, v: f32) -> f32 {
        let tri = self.indices.get(prim as usize);
        match tri.and_then(|&tri| triangle_uv(self.uvs.as_deref(), tri, u, v)) {
            Some(uv) => self.alpha.evaluate(uv).x,
            None => 1.0,
        }
    }
}

impl HitFilter for AlphaCutout {
    fn keeps(&self, prim: u32, u: f32, v: f32, origin: Vec3, direction: Vec3) -> bool {
        self.rule.keeps(self.alpha_at(prim, u, v), || ray_number(origin, direction))
    }
}

/// A number in [0, 1) that depends on the ray alone: the bits of its origin and direction
/// hashed (pbrt-v4's `HashFloat(ray.o, ray.d)` does the same), so one ray decides the same at
/// every candidate hit it meets again, on any thread.
pub fn ray_number(origin: Vec3, direction: Vec3) -> f32 {
    let bits = |a: f32, b: f32| a.to_bits() as u64 | (b.to_bits() as u64) << 32;
    let h = hash3(bits(origin.x, origin.y), bits(origin.z, direction.x), bits(direction.y, direction.z));
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_mesh(uvs: Option<Vec<Vec2>>) -> TriangleMesh {
        TriangleMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            indices: vec![[0, 1, 2], [0, 2, 3]],
            uvs,
            ..Default::default()
        }
    }

    /// α = 1 left of u = ½, 0 right of it (a checkerboard of one column pair).
    fn half_mask(rule: AlphaRule) -> AlphaMask {
        let texture = Texture::Checkerboard {
            mapping: crate::texture::UvMapping { su: 2.0, sv: 0.0, du: 0.0, dv: 0.0 },
            tex1: Box::new(Texture::Constant(Vec3::ONE)),
            tex2: Box::new(Texture::Constant(Vec3::ZERO)),
        };
        AlphaMask { texture, rule }
    }

    #[test]
    fn alpha_is_read_at_the_hits_surface_coordinates() {
        let uvs = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let cut = AlphaCutout::new(&half_mask(AlphaRule::ZeroCuts), &quad_mesh(Some(uvs))).unwrap();
        // Triangle 0 at barycentric (u, v): uv = (u + v, v).
        assert_eq!(cut.alpha_at(0, 0.2, 0.1), 1.0);
        assert_eq!(cut.alpha_at(0, 0.7, 0.1), 0.0);
        // Triangle 1 (0, 2, 3): uv = (u, u + v).
        assert_eq!(cut.alpha_at(1, 0.3, 0.5), 1.0);
        assert_eq!(cut.alpha_at(1, 0.8, 0.1), 0.0);
        let (o, d) = (Vec3::new(0.5, 0.5, 1.0), -Vec3::Z);
        assert!(cut.keeps(0, 0.2, 0.1, o, d));
        assert!(!cut.keeps(0, 0.7, 0.1, o, d));
        // A triangle the mesh does not have is kept (no panic inside Embree's traversal).
        assert!(cut.keeps(7, 0.5, 0.5, o, d));
    }

    #[test]
    fn a_mask_that_never_cuts_is_no_filter() {
        let mesh = quad_mesh(None);
        let constant = |a: f32, rule| AlphaMask { texture: Texture::Constant(Vec3::splat(a)), rule };
        assert!(AlphaCutout::new(&constant(0.5, AlphaRule::ZeroCuts), &mesh).is_none());
        assert!(AlphaCutout::new(&constant(1.0, AlphaRule::Stochastic), &mesh).is_none());
        assert!(AlphaCutout::new(&constant(0.5, AlphaRule::Stochastic), &mesh).is_some());
        assert!(AlphaCutout::new(&constant(0.0, AlphaRule::ZeroCuts), &mesh).is_some());
    }

    /// Under pbrt-v4's rule a constant α lets a share 1 − α of the rays through, each ray
    /// deciding the same every time.
    #[test]
    fn a_fractional_alpha_keeps_that_share_of_the_rays() {
        let mask = AlphaMask { texture: Texture::Constant(Vec3::splat(0.3)), rule: AlphaRule::Stochastic };
        let cut = AlphaCutout::new(&mask, &quad_mesh(None)).unwrap();
        let n = 20_000;
        let rays = (0..n).map(|i| {
            let t = i as f32 / n as f32;
            (Vec3::new(t, 1.0 - t, 2.0), Vec3::new(0.1 * t, -0.2, -1.0).normalize())
        });
        let kept = rays.clone().filter(|&(o, d)| cut.keeps(0, 0.3, 0.3, o, d)).count();
        let share = kept as f64 / n as f64;
        assert!((share - 0.3).abs() < 0.02, "kept {share}");
        assert!(rays.clone().all(|(o, d)| cut.keeps(0, 0.3, 0.3, o, d) == cut.keeps(1, 0.1, 0.6, o, d)));
        let numbers: Vec<f32> = rays.map(|(o, d)| ray_number(o, d)).collect();
        assert!(numbers.iter().all(|&x| (0.0..1.0).contains(&x)));
    }
}
