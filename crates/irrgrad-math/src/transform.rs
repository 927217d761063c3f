//! pbrt's transform directives as matrices (glam's `Mat4`, column vectors).
use glam::{Mat4, Vec3};

/// pbrt's `LookAt`: the camera-from-world matrix (the inverse of the matrix whose columns are
/// right, up, dir and the eye). Camera space is left-handed, looking along +z.
pub fn look_at(eye: Vec3, look: Vec3, up: Vec3) -> Mat4 {
    let dir = (look - eye).normalize();
    let right = up.normalize().cross(dir).normalize();
    let new_up = dir.cross(right);
    let world_from_camera = Mat4::from_cols(right.extend(0.0), new_up.extend(0.0), dir.extend(0.0), eye.extend(1.0));
    world_from_camera.inverse()
}

/// `Rotate angle x y z` (degrees, about an arbitrary axis).
pub fn rotate(degrees: f32, axis: Vec3) -> Mat4 {
    Mat4::from_axis_angle(axis.normalize(), degrees.to_radians())
}

/// `Transform` / `ConcatTransform` take 16 numbers column by column; glam's from_cols_array is
/// column-major too, so they map directly.
pub fn from_pbrt_numbers(m: &[f32; 16]) -> Mat4 {
    Mat4::from_cols_array(m)
}

/// Whether a transform mirrors space (negative determinant of its 3x3 part).
pub fn swaps_handedness(m: &Mat4) -> bool {
    glam::Mat3::from_mat4(*m).determinant() < 0.0
}
