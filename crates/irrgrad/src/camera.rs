//! pbrt's perspective camera, a pinhole or a thin lens: raster (0,0) is the top-left pixel;
//! camera space looks along +z.
use crate::embree::Ray;
use crate::scene::{CameraDesc, FovAxis};
use glam::{Mat4, Vec2, Vec3};
use irrgrad_math::warp::concentric_disk;

#[derive(Clone, Debug)]
pub struct Camera {
    world_from_camera: Mat4,
    origin: Vec3,
    width: u32,
    height: u32,
    /// Screen window [xmin, xmax, ymin, ymax] on the plane z = 1 (already scaled by tan(fov/2)).
    window: [f32; 4],
    /// Depths along the view axis where camera rays start and end.
    near_clip: f32,
    far_clip: f32,
    /// A thin lens ([`CameraDesc::lens_radius`]); radius 0 is a pinhole.
    lens_radius: f32,
    focal_distance: f32,
}

impl Camera {
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Camera {
        let aspect = width as f32 / height as f32;
        let base = desc.screen_window.unwrap_or(if aspect >= 1.0 {
            [-aspect, aspect, -1.0, 1.0]
        } else {
            [-1.0, 1.0, -1.0 / aspect, 1.0 / aspect]
        });
        // The half extent `fov_degrees` spans, in units of the unscaled window (pbrt: the shorter
        // side, 1).
        let (hx, hy) = (base[1], base[3]);
        let spanned = match desc.fov_axis {
            FovAxis::Smaller => 1.0,
            FovAxis::X => hx,
            FovAxis::Y => hy,
            FovAxis::Diagonal => hx.hypot(hy),
            FovAxis::Larger => hx.max(hy),
        };
        let scale = (desc.fov_degrees.to_radians() * 0.5).tan() / spanned;
        let window = base.map(|w| w * scale);
        let origin = desc.world_from_camera.transform_point3(Vec3::ZERO);
        let (near_clip, far_clip) = (desc.near_clip, desc.far_clip);
        Camera {
            world_from_camera: desc.world_from_camera,
            origin,
            width,
            height,
            window,
            near_clip,
            far_clip,
            lens_radius: desc.lens_radius,
            focal_distance: desc.focal_distance,
        }
    }

    /// The camera's fields as text, for binding cache files (each float exactly, as Rust
    /// prints it: the shortest text that reads back to the same bits).
    pub fn binding_text(&self) -> String {
        let m = self.world_from_camera.to_cols_array();
        let floats: Vec<String> = m.iter().chain(&self.window).map(|v| v.to_string()).collect();
        let lens =
            if self.has_lens() { format!(" lens {} {}", self.lens_radius, self.focal_distance) } else { String::new() };
        format!(
            "world_from_camera {} window {} clip {} {}{lens}",
            floats[..16].join(" "),
            floats[16..].join(" "),
            self.near_clip,
            self.far_clip
        )
    }

    /// Whether rays leave a lens (depth of field) rather than one point.
    pub fn has_lens(&self) -> bool {
        self.lens_radius > 0.0
    }

    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    pub fn position(&self) -> Vec3 {
        self.origin
    }

    /// The pinhole ray through the raster position `raster` (pixels, may be fractional), from
    /// the lens's centre: what the camera sees there, for probes of the image (corner rays,
    /// footprints). Its direction has unit length.
    pub fn ray(&self, raster: Vec2) -> Ray {
        self.ray_from(raster, Vec2::ZERO)
    }

    /// A camera sample's ray through `raster` from the point of the lens that `lens` (a point of
    /// the unit square) picks by the concentric map: all such rays through one raster position
    /// meet on the plane of focus, `focal_distance` along the view axis (the thin lens; pbrt-v4's
    /// `PerspectiveCamera`). A pinhole camera's is [`Camera::ray`].
    pub fn lens_ray(&self, raster: Vec2, lens: Vec2) -> Ray {
        self.ray_from(raster, self.lens_radius * concentric_disk(lens))
    }

    /// The ray through `raster` from `lens` (camera space, on the plane z = 0).
    fn ray_from(&self, raster: Vec2, lens: Vec2) -> Ray {
        let [x0, x1, y0, y1] = self.window;
        let sx = x0 + (x1 - x0) * raster.x / self.width as f32;
        let sy = y1 - (y1 - y0) * raster.y / self.height as f32;
        let pinhole = Vec3::new(sx, sy, 1.0);
        // A lens ray aims where the pinhole ray meets the plane of focus, pinhole·focal_distance.
        let (origin, through) = if lens == Vec2::ZERO {
            (self.origin, pinhole)
        } else {
            let at = lens.extend(0.0);
            (self.world_from_camera.transform_point3(at), pinhole * self.focal_distance - at)
        };
        let dir = self.world_from_camera.transform_vector3(through).normalize();
        if self.near_clip == 0.0 && self.far_clip == f32::INFINITY {
            return Ray::new(origin, dir);
        }
        // Depth d along the axis is distance d·|through|/through.z along this ray.
        let stretch = through.length() / through.z;
        Ray::segment(origin, dir, self.near_clip * stretch, self.far_clip * stretch)
    }

    /// Width in world units of one pixel's footprint at distance `distance` along the view axis,
    /// for screen-space record spacing.
    pub fn pixel_footprint(&self, distance: f32) -> f32 {
        let [x0, x1, ..] = self.window;
        let per_pixel = (x1 - x0) / self.width as f32;
        let scale = self.world_from_camera.transform_vector3(Vec3::X).length();
        distance * per_pixel * scale
    }

    /// Projects a world point to raster coordinates, if it is in front of the camera.
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        let c = self.world_from_camera.inverse().transform_point3(p);
        if c.z <= 0.0 {
            return None;
        }
        let (sx, sy) = (c.x / c.z, c.y / c.z);
        let [x0, x1, y0, y1] = self.window;
        Some(Vec2::new((sx - x0) / (x1 - x0) * self.width as f32, (y1 - sy) / (y1 - y0) * self.height as f32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(lens_radius: f32, focal_distance: f32) -> Camera {
        let world_from_camera = Mat4::look_at_rh(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, Vec3::Y).inverse()
            * Mat4::from_scale(Vec3::new(-1.0, 1.0, -1.0));
        let desc =
            CameraDesc { world_from_camera, fov_degrees: 50.0, lens_radius, focal_distance, ..Default::default() };
        Camera::new(&desc, 64, 48)
    }

    /// Every ray of a thin lens through one raster position leaves the lens disk around the
    /// camera's centre and meets the pinhole ray on the plane of focus; with radius 0 it is the
    /// pinhole ray itself.
    #[test]
    fn lens_rays_through_a_raster_position_meet_on_the_plane_of_focus() {
        let (lens, pinhole) = (camera(0.2, 4.0), camera(0.0, 4.0));
        let axis = lens.world_from_camera.transform_vector3(Vec3::Z).normalize();
        for raster in [Vec2::new(0.5, 0.5), Vec2::new(32.0, 24.0), Vec2::new(63.2, 3.7)] {
            let centre = pinhole.ray(raster);
            assert_eq!(pinhole.lens_ray(raster, Vec2::new(0.9, 0.1)).direction, centre.direction);
            // Where the pinhole ray crosses the plane of focus (4 along the view axis).
            let focus = centre.origin + centre.direction * (4.0 / centre.direction.dot(axis));
            for u in [Vec2::new(0.1, 0.2), Vec2::new(0.9, 0.5), Vec2::new(0.5, 0.99), Vec2::new(0.0, 0.0)] {
                let r = lens.lens_ray(raster, u);
                let off = r.origin - lens.origin;
                assert!(off.length() <= 0.2 + 1e-5 && off.dot(axis).abs() < 1e-5, "lens point {off}");
                let t = (focus - r.origin).dot(axis) / r.direction.dot(axis);
                assert!((r.origin + r.direction * t - focus).length() < 1e-4, "{raster} {u}");
                assert!((r.direction.length() - 1.0).abs() < 1e-5);
            }
        }
    }
}
