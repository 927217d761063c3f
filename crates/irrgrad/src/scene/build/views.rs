//! irrgrad's additions for cameras pbrt cannot spell: cameras chosen by name (`--camera`),
//! each with a vertical field of view, clip depths and a film shape of its own (glTF), and the
//! default view framing everything placed when a scene has no camera.
use super::params::{self, Want};
use super::{syntax, SceneBuilder};
use crate::scene::entity::NamedCameraEntity;
use crate::scene::{CameraDesc, FilmDesc, FovAxis, Geometry, NamedCamera, SceneError};
use glam::{Mat4, Vec3};

impl SceneBuilder {
    /// A camera `--camera` may choose by one of its names or its index: a pinhole at
    /// `world_from_camera` with `"float fov"` degrees spanning the image's height,
    /// `"float nearclip"`/`"float farclip"` (default 0 and ∞) and an optional film size
    /// `"integer xresolution"`/`"integer yresolution"`.
    pub fn named_camera(&mut self, e: NamedCameraEntity) -> Result<(), SceneError> {
        let loc = e.location.to_string();
        let p = &e.params;
        let spec = [
            ("fov", Want::Num),
            ("nearclip", Want::Num),
            ("farclip", Want::Num),
            ("xresolution", Want::Num),
            ("yresolution", Want::Num),
        ];
        params::check(p, &spec, "Camera", &loc, &mut self.scene.warnings).map_err(|m| syntax(&e.location, m))?;
        let fov = p.float("fov").unwrap_or(90.0);
        if !(fov > 0.0 && fov <= 180.0) {
            return Err(syntax(&e.location, format!("Camera: fov {fov} must lie in (0, 180] degrees")));
        }
        let film_size = match (p.float("xresolution"), p.float("yresolution")) {
            (Some(w), Some(h)) if w >= 1.0 && h >= 1.0 => Some((w as u32, h as u32)),
            (None, None) => None,
            _ => return Err(syntax(&e.location, "Camera: xresolution and yresolution must both be at least 1".into())),
        };
        let camera = CameraDesc {
            world_from_camera: e.world_from_camera,
            fov_degrees: fov as f32,
            screen_window: None,
            fov_axis: FovAxis::Y,
            near_clip: p.float("nearclip").unwrap_or(0.0) as f32,
            far_clip: p.float("farclip").unwrap_or(f64::INFINITY) as f32,
            ..Default::default()
        };
        self.scene.cameras.push(NamedCamera { names: e.names, camera, film_size });
        Ok(())
    }

    /// Makes the first named camera the one that renders, on the film it asks for (else the
    /// default film); `false` when there is none.
    pub fn use_first_named_camera(&mut self) -> bool {
        let Some(first) = self.scene.cameras.first() else { return false };
        let film = FilmDesc::default();
        let (width, height) = first.film_size.unwrap_or((film.width, film.height));
        self.scene.camera = first.camera.clone();
        self.scene.film = FilmDesc { width, height, ..film };
        true
    }

    /// The default view ([`framing_camera`]) of the bounds of every mesh placed so far, in the
    /// world or by an instance, on the default film.
    pub fn frame_scene(&mut self) {
        let mut bounds = Bounds::EMPTY;
        for shape in &self.scene.shapes {
            match &shape.geometry {
                Geometry::Triangles(mesh) => mesh.positions.iter().for_each(|p| bounds.grow(*p)),
                Geometry::Sphere { center, radius, .. } => {
                    bounds.grow(*center - Vec3::splat(*radius));
                    bounds.grow(*center + Vec3::splat(*radius));
                }
            }
        }
        for instance in &self.scene.instances {
            for shape in &self.scene.objects[instance.object].shapes {
                if let Geometry::Triangles(mesh) = &shape.geometry {
                    let mut own = Bounds::EMPTY;
                    mesh.positions.iter().for_each(|p| own.grow(*p));
                    own.corners(&instance.world_from_object, &mut bounds);
                }
            }
        }
        self.scene.camera = framing_camera(bounds.lo, bounds.hi);
        self.scene.film = FilmDesc::default();
    }
}

/// An axis-aligned box, empty when `lo > hi`.
#[derive(Clone, Copy)]
struct Bounds {
    lo: Vec3,
    hi: Vec3,
}

impl Bounds {
    const EMPTY: Bounds = Bounds { lo: Vec3::splat(f32::MAX), hi: Vec3::splat(f32::MIN) };

    fn grow(&mut self, p: Vec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }

    /// Grows `out` by this box's eight corners moved by `m`.
    fn corners(&self, m: &Mat4, out: &mut Bounds) {
        let Bounds { lo, hi } = *self;
        for k in 0..8 {
            let corner = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            out.grow(m.transform_point3(corner));
        }
    }
}

/// The view for a scene without a camera: from the bounds' centre, 2.8 bounding radii away
/// towards +Z and a little above (direction (0, 0.3, 1)), looking at the centre with +Y up and a
/// 45° field of view, so the bounding sphere fits the image (2.8 > 1 / sin 22.5° ≈ 2.61).
pub fn framing_camera(lo: Vec3, hi: Vec3) -> CameraDesc {
    let (lo, hi) = if lo.cmple(hi).all() { (lo, hi) } else { (Vec3::ZERO, Vec3::ZERO) };
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let eye = center + Vec3::new(0.0, 0.3, 1.0).normalize() * radius * 2.8;
    let world_from_camera = view_frame(eye, center - eye, Vec3::Y).unwrap_or(Mat4::IDENTITY);
    CameraDesc { world_from_camera, fov_degrees: 45.0, screen_window: None, ..Default::default() }
}

/// The camera-to-world matrix of a camera at `eye` looking along `forward` with `up` towards the
/// image's top and `forward × up` to its right (so the image is not mirrored).
pub fn view_frame(eye: Vec3, forward: Vec3, up: Vec3) -> Option<Mat4> {
    let f = forward.normalize_or_zero();
    let r = f.cross(up).normalize_or_zero();
    if f == Vec3::ZERO || r == Vec3::ZERO || !eye.is_finite() {
        return None;
    }
    let u = r.cross(f);
    Some(Mat4::from_cols(r.extend(0.0), u.extend(0.0), f.extend(0.0), eye.extend(1.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_camera_looks_at_the_centre() {
        let c = framing_camera(Vec3::splat(-1.0), Vec3::splat(1.0));
        let eye = c.world_from_camera.transform_point3(Vec3::ZERO);
        let dir = c.world_from_camera.transform_vector3(Vec3::Z);
        assert!(eye.z > 0.0 && eye.y > 0.0);
        assert!(dir.normalize().abs_diff_eq((-eye).normalize(), 1e-5));
        assert!((eye.length() - 3.0f32.sqrt() * 2.8).abs() < 1e-4);
    }
}
