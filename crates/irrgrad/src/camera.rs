//! pbrt's perspective camera: raster (0,0) is the top-left pixel; camera space looks along +z.
use crate::embree::Ray;
use crate::scene::{CameraDesc, FovAxis};
use glam::{Mat4, Vec2, Vec3};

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
        Camera { world_from_camera: desc.world_from_camera, origin, width, height, window, near_clip, far_clip }
    }

    /// The camera's fields as text, for binding cache files (each float exactly, as Rust
    /// prints it: the shortest text that reads back to the same bits).
    pub fn binding_text(&self) -> String {
        let m = self.world_from_camera.to_cols_array();
        let floats: Vec<String> = m.iter().chain(&self.window).map(|v| v.to_string()).collect();
        format!(
            "world_from_camera {} window {} clip {} {}",
            floats[..16].join(" "),
            floats[16..].join(" "),
            self.near_clip,
            self.far_clip
        )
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

    /// The camera ray through the raster position `raster` (pixels, may be fractional).
    /// Its direction has unit length.
    pub fn ray(&self, raster: Vec2) -> Ray {
        let [x0, x1, y0, y1] = self.window;
        let sx = x0 + (x1 - x0) * raster.x / self.width as f32;
        let sy = y1 - (y1 - y0) * raster.y / self.height as f32;
        let dir = self.world_from_camera.transform_vector3(Vec3::new(sx, sy, 1.0)).normalize();
        if self.near_clip == 0.0 && self.far_clip == f32::INFINITY {
            return Ray::new(self.origin, dir);
        }
        // Depth d along the axis is distance d·|(sx, sy, 1)| along this ray.
        let stretch = Vec3::new(sx, sy, 1.0).length();
        Ray::segment(self.origin, dir, self.near_clip * stretch, self.far_clip * stretch)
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
