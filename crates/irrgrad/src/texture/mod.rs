//! Textures: what a material's reflectance is at a surface point's (u, v).
//!
//! pbrt's `Texture` classes irrgrad renders — `constant`, `imagemap`, `scale`, `mix` and 2D
//! `checkerboard` — with pbrt's uv mapping (s, t) = (su·u + du, sv·v + dv). Image lookups are
//! bilinear with repeat wrapping; texture space has (0, 0) at the image's lower-left corner, as
//! in pbrt (the image's top row is t = 1). Float textures are the same tree with grey values
//! (an RGB image read as a float texture is the mean of its channels, as pbrt-v4 does).
pub mod image;

pub use image::{Encoding, Image, ImageError};

use glam::{Vec2, Vec3};
use std::sync::Arc;

/// pbrt's 2D uv mapping: (s, t) = (su·u + du, sv·v + dv).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvMapping {
    pub su: f32,
    pub sv: f32,
    pub du: f32,
    pub dv: f32,
}

impl Default for UvMapping {
    fn default() -> Self {
        UvMapping { su: 1.0, sv: 1.0, du: 0.0, dv: 0.0 }
    }
}

impl UvMapping {
    pub fn map(&self, uv: Vec2) -> Vec2 {
        Vec2::new(self.su * uv.x + self.du, self.sv * uv.y + self.dv)
    }
}

/// A texture: a constant (as cheap as a plain colour) or a small tree evaluated per hit.
#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    Constant(Vec3),
    /// An image looked up bilinearly at the mapped (s, t), times `scale`; `invert` gives
    /// 1 − value (pbrt-v4); `grey` averages the channels (a float texture).
    Image {
        image: Arc<Image>,
        mapping: UvMapping,
        scale: f32,
        invert: bool,
        grey: bool,
    },
    /// `tex1` where ⌊s⌋ + ⌊t⌋ is even, else `tex2` (pbrt's 2D checkerboard, unfiltered).
    Checkerboard {
        mapping: UvMapping,
        tex1: Box<Texture>,
        tex2: Box<Texture>,
    },
    /// The product of two textures.
    Scale(Box<Texture>, Box<Texture>),
    /// (1 − amount)·tex1 + amount·tex2; `amount` is a float texture (its first channel).
    Mix {
        tex1: Box<Texture>,
        tex2: Box<Texture>,
        amount: Box<Texture>,
    },
}

impl From<Vec3> for Texture {
    fn from(v: Vec3) -> Texture {
        Texture::Constant(v)
    }
}

/// A constant texture compares equal to its colour (so `material.reflectance == colour` reads).
impl PartialEq<Vec3> for Texture {
    fn eq(&self, other: &Vec3) -> bool {
        matches!(self, Texture::Constant(c) if c == other)
    }
}

impl Default for Texture {
    fn default() -> Self {
        Texture::Constant(Vec3::splat(0.5))
    }
}

impl Texture {
    /// The value at surface coordinates `uv`.
    pub fn evaluate(&self, uv: Vec2) -> Vec3 {
        match self {
            Texture::Constant(c) => *c,
            Texture::Image { image, mapping, scale, invert, grey } => {
                let st = mapping.map(uv);
                // Texture t runs up from the image's bottom row; image rows run down.
                let mut v = image.bilinear(Vec2::new(st.x, 1.0 - st.y)) * *scale;
                if *grey {
                    v = Vec3::splat((v.x + v.y + v.z) / 3.0);
                }
                if *invert {
                    v = (Vec3::ONE - v).max(Vec3::ZERO);
                }
                v
            }
            Texture::Checkerboard { mapping, tex1, tex2 } => {
                let st = mapping.map(uv);
                if (st.x.floor() as i64 + st.y.floor() as i64).rem_euclid(2) == 0 {
                    tex1.evaluate(uv)
                } else {
                    tex2.evaluate(uv)
                }
            }
            Texture::Scale(a, b) => a.evaluate(uv) * b.evaluate(uv),
            Texture::Mix { tex1, tex2, amount } => {
                let t = amount.evaluate(uv).x;
                tex1.evaluate(uv) * (1.0 - t) + tex2.evaluate(uv) * t
            }
        }
    }

    /// The value when it does not depend on the surface point.
    pub fn constant(&self) -> Option<Vec3> {
        match self {
            Texture::Constant(c) => Some(*c),
            _ => None,
        }
    }

    /// Whether the texture reads the surface coordinates.
    pub fn varies(&self) -> bool {
        !matches!(self, Texture::Constant(_))
    }

    /// A single representative colour: the constant, or the mean over one repeat of the
    /// texture space (images by their texel mean, checkerboards half and half). For places that
    /// need one colour (a light's power, `mix` of named materials, fingerprints).
    pub fn average(&self) -> Vec3 {
        match self {
            Texture::Constant(c) => *c,
            Texture::Image { image, scale, invert, grey, .. } => {
                let mut v = image.average() * *scale;
                if *grey {
                    v = Vec3::splat((v.x + v.y + v.z) / 3.0);
                }
                if *invert {
                    v = (Vec3::ONE - v).max(Vec3::ZERO);
                }
                v
            }
            Texture::Checkerboard { tex1, tex2, .. } => (tex1.average() + tex2.average()) * 0.5,
            Texture::Scale(a, b) => a.average() * b.average(),
            Texture::Mix { tex1, tex2, amount } => {
                let t = amount.average().x;
                tex1.average() * (1.0 - t) + tex2.average() * t
            }
        }
    }

    /// Every image the texture reads (for memory estimates).
    pub fn images<'a>(&'a self, out: &mut Vec<&'a Arc<Image>>) {
        match self {
            Texture::Constant(_) => {}
            Texture::Image { image, .. } => out.push(image),
            Texture::Checkerboard { tex1, tex2, .. } | Texture::Scale(tex1, tex2) => {
                tex1.images(out);
                tex2.images(out);
            }
            Texture::Mix { tex1, tex2, amount } => {
                tex1.images(out);
                tex2.images(out);
                amount.images(out);
            }
        }
    }
}

impl irrgrad_math::fingerprint::Fingerprint for UvMapping {
    fn fingerprint(&self, h: &mut irrgrad_math::fingerprint::Fnv64) {
        h.of(&self.su).of(&self.sv).of(&self.du).of(&self.dv);
    }
}

/// An image by its size and mean (hashing every texel of a large map would cost more than the
/// render's setup).
impl irrgrad_math::fingerprint::Fingerprint for Texture {
    fn fingerprint(&self, h: &mut irrgrad_math::fingerprint::Fnv64) {
        match self {
            Texture::Constant(c) => h.u64(0).of(c),
            Texture::Image { image, mapping, scale, invert, grey } => h
                .u64(1)
                .of(&image.width)
                .of(&image.height)
                .of(&image.average())
                .of(mapping)
                .of(scale)
                .of(invert)
                .of(grey),
            Texture::Checkerboard { mapping, tex1, tex2 } => h.u64(2).of(mapping).of(tex1.as_ref()).of(tex2.as_ref()),
            Texture::Scale(a, b) => h.u64(3).of(a.as_ref()).of(b.as_ref()),
            Texture::Mix { tex1, tex2, amount } => h.u64(4).of(tex1.as_ref()).of(tex2.as_ref()).of(amount.as_ref()),
        };
    }
}
