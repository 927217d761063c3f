//! Counter-based random numbers: every sample is a hash of its logical indices (pixel, sample,
//! dimension), so images do not depend on thread count or scheduling.
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// SplitMix64's finaliser: a bijective 64-bit mix with good avalanche.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// Hashes a tuple of logical indices to 64 random bits.
#[inline]
pub fn hash3(a: u64, b: u64, c: u64) -> u64 {
    mix64(mix64(mix64(a ^ 0x9e3779b97f4a7c15).wrapping_add(b)).wrapping_add(c))
}

/// A uniform float in [0, 1) from 64 random bits (24 bits of mantissa).
#[inline]
pub fn to_unit(bits: u64) -> f32 {
    (bits >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// A stream of random numbers for one logical sample: `(domain, sample)` name it, and each call
/// advances the dimension. Domains keep unrelated uses apart (pixel index, record index, ...).
#[derive(Clone, Copy, Debug)]
pub struct Stream {
    key: u64,
    sample: u64,
    dimension: u64,
}

impl Stream {
    pub fn new(domain: u64, sample: u64) -> Stream {
        Stream { key: mix64(domain), sample, dimension: 0 }
    }
    /// A stream derived from this one for a sub-task (e.g. one gather stratum).
    pub fn child(&self, index: u64) -> Stream {
        Stream { key: hash3(self.key, self.sample, self.dimension ^ 0xa5a5_0000_0000), sample: index, dimension: 0 }
    }
    /// The next uniform number in [0, 1). (A stream is endless, so it is not an `Iterator`.)
    #[allow(clippy::should_implement_trait)]
    #[inline]
    pub fn next(&mut self) -> f32 {
        let u = to_unit(hash3(self.key, self.sample, self.dimension));
        self.dimension += 1;
        u
    }
    #[inline]
    pub fn next2(&mut self) -> Vec2 {
        Vec2::new(self.next(), self.next())
    }
}

/// Kensler's hash-based permutation of [0, n): element `i` of permutation `seed`.
pub fn permute(mut i: u32, n: u32, seed: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= seed;
        i = i.wrapping_mul(0xe170893d);
        i ^= seed >> 16;
        i ^= (i & w) >> 4;
        i ^= seed >> 8;
        i = i.wrapping_mul(0x0929eb3f);
        i ^= seed >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | seed >> 27);
        i = i.wrapping_mul(0x6935fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dcb303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e501cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return (i.wrapping_add(seed)) % n;
        }
    }
}

/// The position in [0,1)² of pixel sample `index` of `count`: a jittered grid when `count` is a
/// square, otherwise N-rooks (one sample per row and per column stratum, columns permuted).
pub fn pixel_sample(index: u32, count: u32, pixel_seed: u64, stream: &mut Stream) -> Vec2 {
    let jitter = stream.next2();
    let side = (count as f32).sqrt().round() as u32;
    if side * side == count {
        let (sx, sy) = (index % side, index / side);
        Vec2::new((sx as f32 + jitter.x) / side as f32, (sy as f32 + jitter.y) / side as f32)
    } else {
        let column = permute(index, count, pixel_seed as u32);
        Vec2::new((index as f32 + jitter.x) / count as f32, (column as f32 + jitter.y) / count as f32)
    }
}

/// Cosine-weighted direction on the hemisphere around +z (pdf = cos θ / π).
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let r = u.x.sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u.x).max(0.0).sqrt())
}

/// Uniform point on a triangle (barycentrics b1, b2; b0 = 1 - b1 - b2).
#[inline]
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let s = u.x.sqrt();
    (1.0 - s, u.y * s)
}

/// Uniform direction on the unit sphere.
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// An orthonormal frame around a unit normal (Duff et al. 2017).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    pub fn new(n: Vec3) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_permutation() {
        for n in [1u32, 2, 3, 7, 16, 100] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let p = permute(i, n, 1234) as usize;
                assert!(!seen[p], "duplicate {p} for n={n}");
                seen[p] = true;
            }
        }
    }

    #[test]
    fn frame_is_orthonormal() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::new(1.0, 2.0, -3.0).normalize()] {
            let f = Frame::new(n);
            assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5 && f.t.dot(n).abs() < 1e-5);
            assert!((f.s.cross(f.t) - n).length() < 1e-5, "right-handed");
        }
    }

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let mut a = Stream::new(7, 3);
        let mut b = Stream::new(7, 3);
        let mut c = Stream::new(7, 4);
        let (x, y, z) = (a.next(), b.next(), c.next());
        assert_eq!(x, y);
        assert_ne!(x, z);
        let mean: f32 = (0..10000).map(|i| Stream::new(1, i).next()).sum::<f32>() / 10000.0;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
    }
}
