//! A quad light's geometry: the parallelogram two triangles make, and a rectangle's sampling
//! uniform in the solid angle it subtends (Ureña, Fajardo & King 2013).
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A parallelogram emitter (a quad light given as two triangles). A rectangle (orthogonal
/// edges) is sampled uniformly in the solid angle it subtends (`SphericalRectangle`): the
/// estimate then carries neither 1/d² nor the emitter's cosine, and the map is area-preserving,
/// so stratified points stay stratified; it is then one light with no parts (pdf 1/Ω). Other
/// parallelograms: `corner + u·ex + v·ey` for
/// (u, v) in the unit square. That map is linear, so it is uniform by area (the density of
/// choosing a triangle by area and a uniform point in it, `AreaLight::sample_triangle`: the
/// pdfs are unchanged) and keeps the strata of a stratified point set as congruent cells of
/// the quad; choosing the triangle with one coordinate and warping it with the square root
/// (`sample_point` on other meshes) stretches strata across the diagonal and the apex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parallelogram {
    pub corner: Vec3,
    pub ex: Vec3,
    pub ey: Vec3,
}

/// A rectangle as seen from a receiver: the local frame and the solid angle (Ureña, Fajardo &
/// King 2013, "An Area-Preserving Parametrization for Spherical Rectangles", §3), in f32.
#[derive(Clone, Copy, Debug)]
pub(super) struct SphericalRectangle {
    origin: Vec3,
    x: Vec3,
    y: Vec3,
    z: Vec3,
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
    z0: f32,
    b0: f32,
    b1: f32,
    k: f32,
    pub(super) solid_angle: f32,
}

/// A rectangle as a receiver sees it ([`Parallelogram::seen_from`]).
pub(super) enum RectangleView {
    /// The receiver is in its plane: no light from it.
    EdgeOn,
    /// Below the solid angle asked for, or too small for its f32 solid angle: sampled by area.
    Small,
    Seen(SphericalRectangle),
}

/// Below this solid angle (sr) a rectangle is sampled by area (`sample` and `pdf` alike): its
/// f32 solid angle, a sum of four angles less 2π, loses digits, and seen that small, 1/d² and
/// the emitter's cosine hardly vary over it.
pub(super) const MIN_RECTANGLE_SOLID_ANGLE: f32 = 1e-3;

impl SphericalRectangle {
    /// The point of the rectangle in direction `u` of the area-preserving map (Ureña et al.
    /// 2013, Algorithm 1): uniform in solid angle, density 1 / `solid_angle`.
    pub(super) fn sample(&self, u: Vec2) -> Vec3 {
        let (u, v) = (u.x, u.y);
        let au = u * self.solid_angle + self.k;
        let fu = (au.cos() * self.b0 - self.b1) / au.sin();
        let cu = ((fu * fu + self.b0 * self.b0).sqrt().recip() * if fu > 0.0 { 1.0 } else { -1.0 }).clamp(-1.0, 1.0);
        let xu = (-(cu * self.z0) / (1.0 - cu * cu).max(f32::MIN_POSITIVE).sqrt()).clamp(self.x0, self.x1);
        let d = (xu * xu + self.z0 * self.z0).sqrt();
        let h0 = self.y0 / (d * d + self.y0 * self.y0).sqrt();
        let h1 = self.y1 / (d * d + self.y1 * self.y1).sqrt();
        let hv = h0 + v * (h1 - h0);
        let hv2 = hv * hv;
        let yv = if hv2 < 1.0 - 1e-6 { (hv * d / (1.0 - hv2).sqrt()).clamp(self.y0, self.y1) } else { self.y1 };
        self.origin + xu * self.x + yv * self.y + self.z0 * self.z
    }
}

impl Parallelogram {
    /// Whether the edges are orthogonal (a rectangle: sampled by solid angle).
    pub(super) fn is_rectangle(&self) -> bool {
        self.ex.dot(self.ey).abs() <= 1e-4 * self.ex.length() * self.ey.length()
    }

    /// The rectangle seen from `o` (Ureña et al. 2013, §3): `EdgeOn` where `o` is in its
    /// plane, `Small` below `min_solid_angle`, and `Small` too where the f32 sum of four angles
    /// less 2π has no digits left (a small rectangle seen at a grazing angle: its light is then
    /// drawn by area, not lost). A rectangle surely that small is told without the four arc
    /// cosines: at height h over its plane and distance r from its nearest point, each dA
    /// subtends h dA / |p − o|³ ≤ h dA / r³, so Ω ≤ A h / r³; below half the threshold the
    /// f32 sum cannot reach it either.
    pub(super) fn seen_from(&self, o: Vec3, min_solid_angle: f32) -> RectangleView {
        let (ex, ey) = (self.ex, self.ey);
        let (exl, eyl) = (ex.length(), ey.length());
        let (x, y) = (ex / exl, ey / eyl);
        let mut z = x.cross(y);
        let origin = o;
        let d = self.corner - origin;
        let (x0, y0, mut z0) = (d.dot(x), d.dot(y), d.dot(z));
        if z0 > 0.0 {
            z0 = -z0;
            z = -z;
        }
        if z0 > -1e-7 * (exl + eyl) {
            return RectangleView::EdgeOn;
        }
        let gap = |lo: f32, len: f32| (lo.max(0.0) + (-(lo + len)).max(0.0)).powi(2);
        let nearest2 = gap(x0, exl) + gap(y0, eyl) + z0 * z0;
        if exl * eyl * -z0 < 0.5 * min_solid_angle * nearest2 * nearest2.sqrt() {
            return RectangleView::Small;
        }
        let (x1, y1) = (x0 + exl, y0 + eyl);
        // Normals of the planes through o and each edge.
        let n0 = Vec3::new(0.0, z0, -y0).normalize();
        let n1 = Vec3::new(-z0, 0.0, x1).normalize();
        let n2 = Vec3::new(0.0, -z0, y1).normalize();
        let n3 = Vec3::new(z0, 0.0, -x0).normalize();
        let angle = |a: Vec3, b: Vec3| (-a.dot(b)).clamp(-1.0, 1.0).acos();
        let (g0, g1, g2, g3) = (angle(n0, n1), angle(n1, n2), angle(n2, n3), angle(n3, n0));
        let k = 2.0 * PI - g2 - g3;
        let solid_angle = g0 + g1 - k;
        if !(solid_angle > 0.0 && solid_angle >= min_solid_angle && solid_angle.is_finite()) {
            return RectangleView::Small;
        }
        RectangleView::Seen(SphericalRectangle {
            origin,
            x,
            y,
            z,
            x0,
            x1,
            y0,
            y1,
            z0,
            b0: n0.z,
            b1: n2.z,
            k,
            solid_angle,
        })
    }

    /// The parallelogram two triangles make, if they make one: a shared diagonal and opposite
    /// corners that sum to the same point.
    pub(super) fn of(corners: &[[Vec3; 3]]) -> Option<Parallelogram> {
        let [t0, t1] = corners else { return None };
        let shared: Vec<Vec3> = t0.iter().filter(|v| t1.contains(v)).copied().collect();
        let [a, c] = shared[..] else { return None };
        let (&b, &d) = (t0.iter().find(|v| !t1.contains(v))?, t1.iter().find(|v| !t0.contains(v))?);
        let (ex, ey) = (b - a, d - a);
        let scale = ex.length().max(ey.length());
        let closes = (b + d - a - c).length() <= 1e-4 * scale;
        (closes && ex.cross(ey).length() > 0.0).then_some(Parallelogram { corner: a, ex, ey })
    }
}
