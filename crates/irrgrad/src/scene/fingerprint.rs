//! The fingerprint of a scene description, which binds cache files and cached references to
//! the scene they were made for.
use super::{AlphaRule, AreaEmission, CameraDesc, Geometry, InstanceDesc, LightDesc, SceneDescription, Shape};
use glam::Vec3;
use irrgrad_math::fingerprint::{Fingerprint, Fnv64};

/// Fingerprint of a scene description: counts, per-shape bounds, materials, emission, lights,
/// the pixel filter and instance transforms (not every vertex: cheap for huge meshes, and a cache made for a
/// scene whose geometry changed without changing any of these is not detected).
pub fn scene_fingerprint(desc: &SceneDescription) -> u64 {
    let mut h = Fnv64::default();
    let shapes = |h: &mut Fnv64, shapes: &[Shape]| {
        h.u64(shapes.len() as u64);
        for s in shapes {
            match &s.geometry {
                Geometry::Triangles(m) => {
                    let (lo, hi) = m
                        .positions
                        .iter()
                        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
                    h.u64(1).u64(m.positions.len() as u64).u64(m.indices.len() as u64).vec3(lo).vec3(hi);
                    h.u64(m.flip_orientation as u64).u64(m.normals.is_some() as u64);
                }
                Geometry::Sphere { center, radius, flip_orientation } => {
                    h.u64(2).vec3(*center).f32(*radius).u64(*flip_orientation as u64);
                }
            }
            h.u64(s.material as u64).of(&s.emission);
            // Only masked shapes add to it (the fingerprints of others stay as they were).
            if let Some(alpha) = &s.alpha {
                let rule = match alpha.rule {
                    AlphaRule::ZeroCuts => -1.0,
                    AlphaRule::Stochastic => -2.0,
                    AlphaRule::Cutoff(c) => c,
                };
                h.str("alpha").of(&alpha.texture).f32(rule);
            }
        }
    };
    shapes(&mut h, &desc.shapes);
    h.u64(desc.objects.len() as u64);
    for o in &desc.objects {
        shapes(&mut h, &o.shapes);
    }
    h.of(&desc.instances);
    h.u64(desc.materials.len() as u64);
    for m in &desc.materials {
        h.of(&m.reflectance).of(&m.bsdf);
    }
    h.of(&desc.lights);
    // A filter other than the one-pixel box changes every pixel (and leaves the fingerprints of
    // scenes without one as they were).
    if !desc.film.filter.is_pixel_box() {
        h.str(&desc.film.filter.describe());
    }
    // So does a clamp of bright samples (likewise only hashed where a scene has one).
    if !desc.film.clamp.is_off() {
        h.str("sample clamp").of(&desc.film.clamp.max_component).of(&desc.film.clamp.max_luminance);
    }
    h.finish()
}

impl Fingerprint for AreaEmission {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.of(&self.radiance).of(&self.two_sided).of(&self.samples);
    }
}

impl Fingerprint for InstanceDesc {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.u64(self.object as u64).of(&self.world_from_object);
    }
}

impl Fingerprint for CameraDesc {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.of(&self.world_from_camera).of(&self.fov_degrees).of(&self.screen_window);
        h.u64(self.fov_axis as u64).of(&self.near_clip).of(&self.far_clip);
    }
}

impl Fingerprint for LightDesc {
    fn fingerprint(&self, h: &mut Fnv64) {
        match self {
            LightDesc::Point { position, intensity } => h.u64(0).of(position).of(intensity),
            LightDesc::Spot { position, direction, intensity, cos_total, cos_falloff_start, falloff } => {
                h.u64(1).of(position).of(direction).of(intensity).of(cos_total).of(cos_falloff_start);
                h.u64(*falloff as u64)
            }
            LightDesc::Distant { direction, irradiance } => h.u64(2).of(direction).of(irradiance),
            LightDesc::Infinite { radiance } => h.u64(3).of(radiance),
            LightDesc::InfiniteMap { filename, image, layout, scale, world_from_light } => h
                .u64(4)
                .str(filename)
                .of(&image.width)
                .of(&image.height)
                .of(&image.average())
                .u64(*layout as u64)
                .of(scale)
                .of(world_from_light),
        };
    }
}
