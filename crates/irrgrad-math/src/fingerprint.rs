//! Fingerprints: 64-bit FNV-1a hashes that bind cache files and cached references to the scene
//! they were made for. Each type hashes its own fields ([`Fingerprint`]), so a fingerprint
//! changes when a value does and never with how a type prints itself.
use glam::{Mat3, Mat4, Vec2, Vec3};

/// 64-bit FNV-1a over bytes: the checksum and fingerprint hash.
#[derive(Clone, Copy, Debug)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    pub fn bytes(&mut self, data: &[u8]) -> &mut Self {
        for &b in data {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }
    pub fn f32(&mut self, v: f32) -> &mut Self {
        self.bytes(&v.to_bits().to_le_bytes())
    }
    pub fn vec3(&mut self, v: Vec3) -> &mut Self {
        self.f32(v.x).f32(v.y).f32(v.z)
    }
    pub fn str(&mut self, s: &str) -> &mut Self {
        self.u64(s.len() as u64).bytes(s.as_bytes())
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// A value that feeds its fields to a fingerprint, in a fixed order.
pub trait Fingerprint {
    fn fingerprint(&self, h: &mut Fnv64);
}

impl Fingerprint for f32 {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.f32(*self);
    }
}

impl Fingerprint for u32 {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.u64(*self as u64);
    }
}

impl Fingerprint for bool {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.u64(*self as u64);
    }
}

impl Fingerprint for Vec2 {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.f32(self.x).f32(self.y);
    }
}

impl Fingerprint for Vec3 {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.vec3(*self);
    }
}

impl Fingerprint for Mat3 {
    fn fingerprint(&self, h: &mut Fnv64) {
        self.to_cols_array().iter().for_each(|v| v.fingerprint(h));
    }
}

impl Fingerprint for Mat4 {
    fn fingerprint(&self, h: &mut Fnv64) {
        self.to_cols_array().iter().for_each(|v| v.fingerprint(h));
    }
}

impl Fingerprint for String {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.str(self);
    }
}

/// `None` and `Some` hash differently, whatever the value.
impl<T: Fingerprint> Fingerprint for Option<T> {
    fn fingerprint(&self, h: &mut Fnv64) {
        match self {
            None => h.u64(0),
            Some(v) => {
                h.u64(1);
                v.fingerprint(h);
                h
            }
        };
    }
}

/// The length first, so that `[a, b] + [c]` and `[a] + [b, c]` differ.
impl<T: Fingerprint> Fingerprint for [T] {
    fn fingerprint(&self, h: &mut Fnv64) {
        h.u64(self.len() as u64);
        self.iter().for_each(|v| v.fingerprint(h));
    }
}

impl<T: Fingerprint> Fingerprint for Vec<T> {
    fn fingerprint(&self, h: &mut Fnv64) {
        self.as_slice().fingerprint(h);
    }
}

impl<T: Fingerprint, const N: usize> Fingerprint for [T; N] {
    fn fingerprint(&self, h: &mut Fnv64) {
        self.as_slice().fingerprint(h);
    }
}

impl Fnv64 {
    /// Feeds `value`'s fields (chains like the other feeders).
    pub fn of(&mut self, value: &impl Fingerprint) -> &mut Self {
        value.fingerprint(self);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_and_their_layout_change_the_fingerprint() {
        let f = |v: &dyn Fn(&mut Fnv64)| {
            let mut h = Fnv64::default();
            v(&mut h);
            h.finish()
        };
        assert_ne!(
            f(&|h| {
                h.of(&vec![1.0f32, 2.0]).of(&vec![3.0f32]);
            }),
            f(&|h| {
                h.of(&vec![1.0f32]).of(&vec![2.0f32, 3.0]);
            })
        );
        assert_ne!(
            f(&|h| {
                h.of(&None::<f32>);
            }),
            f(&|h| {
                h.of(&Some(0.0f32));
            })
        );
        assert_ne!(
            f(&|h| {
                h.of(&0.0f32);
            }),
            f(&|h| {
                h.of(&-0.0f32);
            })
        );
        assert_eq!(
            f(&|h| {
                h.of(&Vec3::X);
            }),
            f(&|h| {
                h.f32(1.0).f32(0.0).f32(0.0);
            })
        );
    }
}
