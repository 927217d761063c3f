//! pbrt's quadrics (partial sphere, disk, cylinder) as object-space triangles.
//!
//! Every triangle is wound so that (p1 − p0) × (p2 − p0) points outward (pbrt's surface normal
//! before `ReverseOrientation`), so `flip_orientation` means the same as for meshes.
use super::TriangleMesh;
use glam::{Vec2, Vec3};

/// Segments around a full circle; partial sweeps get a proportional share.
const FULL_CIRCLE_SEGMENTS: usize = 64;
/// Segments from pole to pole of a full sphere.
const SPHERE_RINGS: usize = 32;

/// Segments for a sweep of `phimax_deg` (clamped to a full circle, so a huge phimax cannot ask
/// for an unbounded grid).
fn phi_segments(phimax_deg: f64) -> usize {
    let sweep = if phimax_deg.is_finite() { phimax_deg.abs().min(360.0) } else { 360.0 };
    ((FULL_CIRCLE_SEGMENTS as f64 * sweep / 360.0).ceil() as usize).max(3)
}

fn clamp_phimax(phimax_deg: f64) -> f64 {
    phimax_deg.clamp(0.0, 360.0).to_radians()
}

/// Builds a (phi × rows) grid of points and triangulates it; drops zero-area triangles (poles).
/// Vertex (i, j) gets uv (i/nu, j/nv): pbrt's (φ/φmax, row parameter) of the quadric.
fn grid(nu: usize, nv: usize, point: impl Fn(usize, usize) -> Vec3) -> TriangleMesh {
    let mut positions = Vec::with_capacity((nu + 1) * (nv + 1));
    let mut uvs = Vec::with_capacity((nu + 1) * (nv + 1));
    for j in 0..=nv {
        for i in 0..=nu {
            positions.push(point(i, j));
            uvs.push(Vec2::new(i as f32 / nu as f32, j as f32 / nv as f32));
        }
    }
    let idx = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut indices = Vec::with_capacity(nu * nv * 2);
    let mut push = |tri: [u32; 3]| {
        let [a, b, c] = tri.map(|k| positions[k as usize]);
        if (b - a).cross(c - a).length_squared() > 0.0 {
            indices.push(tri);
        }
    };
    for j in 0..nv {
        for i in 0..nu {
            push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    TriangleMesh { positions, indices, normals: None, uvs: Some(uvs), flip_orientation: false }
}

/// A sphere of `radius` about the origin, clipped to zmin..zmax and swept over phimax degrees.
pub fn sphere(radius: f64, zmin: f64, zmax: f64, phimax_deg: f64) -> TriangleMesh {
    let r = radius.abs();
    let (z0, z1) = (zmin.min(zmax).clamp(-r, r), zmin.max(zmax).clamp(-r, r));
    // pbrt's theta runs from the z0 end to the z1 end (cos θ = z / r).
    let (t0, t1) = ((z0 / r).clamp(-1.0, 1.0).acos(), (z1 / r).clamp(-1.0, 1.0).acos());
    let phimax = clamp_phimax(phimax_deg);
    let nu = phi_segments(phimax_deg);
    let nv = ((SPHERE_RINGS as f64 * (t0 - t1).abs() / std::f64::consts::PI).ceil() as usize).max(1);
    // Rows go up in z; columns go in +phi, so (dphi × dz) is outward.
    grid(nu, nv, |i, j| {
        let phi = phimax * i as f64 / nu as f64;
        let theta = t0 + (t1 - t0) * j as f64 / nv as f64;
        let (s, c) = (theta.sin(), theta.cos());
        Vec3::new((r * s * phi.cos()) as f32, (r * s * phi.sin()) as f32, (r * c) as f32)
    })
}

/// A disk (annulus from `inner` to `radius`) in the plane z = `height`, facing +z.
pub fn disk(height: f64, radius: f64, inner: f64, phimax_deg: f64) -> TriangleMesh {
    let phimax = clamp_phimax(phimax_deg);
    let nu = phi_segments(phimax_deg);
    let (ri, ro) = (inner.abs().min(radius.abs()), inner.abs().max(radius.abs()));
    // Row 0 is the inner rim, row 1 the outer: (dr × dphi) is +z, so rows run outward and the
    // grid's (dphi, drow) order is reversed by swapping the column direction.
    grid(nu, 1, |i, j| {
        let phi = phimax * (nu - i) as f64 / nu as f64;
        let rr = if j == 0 { ri } else { ro };
        Vec3::new((rr * phi.cos()) as f32, (rr * phi.sin()) as f32, height as f32)
    })
}

/// A cylinder of `radius` about the z axis from zmin to zmax, swept over phimax degrees.
pub fn cylinder(radius: f64, zmin: f64, zmax: f64, phimax_deg: f64) -> TriangleMesh {
    let phimax = clamp_phimax(phimax_deg);
    let nu = phi_segments(phimax_deg);
    let (z0, z1) = (zmin.min(zmax), zmin.max(zmax));
    let r = radius.abs();
    grid(nu, 1, |i, j| {
        let phi = phimax * i as f64 / nu as f64;
        let z = if j == 0 { z0 } else { z1 };
        Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
    })
}
