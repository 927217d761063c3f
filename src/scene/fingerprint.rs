//! The fingerprint of a scene description, which binds cache files and cached references to
//! the scene they were made for.
use super::{Geometry, SceneDescription, Shape};
use crate::fingerprint::Fnv64;
use glam::Vec3;

/// Fingerprint of a scene description: counts, per-shape bounds, materials, emission, lights
/// and instance transforms (not every vertex: cheap for huge meshes, and a cache made for a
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
            h.u64(s.material as u64).str(&format!("{:?}", s.emission));
        }
    };
    shapes(&mut h, &desc.shapes);
    h.u64(desc.objects.len() as u64);
    for o in &desc.objects {
        shapes(&mut h, &o.shapes);
    }
    h.str(&format!("{:?}", desc.instances));
    // Constant reflectances print as `Vec3`s, as before textures (so fingerprints stay).
    let reflectances: Vec<String> = desc.materials.iter().map(|m| m.reflectance.fingerprint_text()).collect();
    h.str(&format!("[{}]", reflectances.join(", ")));
    // Non-Lambertian scattering (only when present, so all-matte scenes keep their fingerprint).
    if desc.materials.iter().any(|m| !m.bsdf.is_diffuse()) {
        h.str(&format!("{:?}", desc.materials.iter().map(|m| m.bsdf).collect::<Vec<_>>()));
    }
    h.str(&format!("{:?}", desc.lights));
    h.finish()
}
