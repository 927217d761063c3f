//! Texture images: decoding (PNG, JPEG, TGA, Radiance HDR through `image`; OpenEXR through `exr`;
//! PFM here), colour decoding to linear RGB, and bilinear lookups with repeat wrapping.
use glam::{Vec2, Vec3};
use std::path::Path;

/// Why an image could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{path}: {message}")]
    Read { path: String, message: String },
}

/// How the integer values of an 8- or 16-bit image map to linear values (pbrt-v4's
/// `encoding`; pbrt-v3's `bool gamma`). Float images (EXR, PFM, HDR) are always linear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Encoding {
    /// The sRGB transfer curve (IEC 61966-2-1), pbrt's default for 8-bit images.
    Srgb,
    Linear,
    /// value = x^γ.
    Gamma(f32),
}

impl Encoding {
    /// Parses pbrt-v4's `"string encoding"`: `sRGB`, `linear` or `gamma G`.
    pub fn parse(s: &str) -> Option<Encoding> {
        let mut words = s.split_whitespace();
        match (words.next()?, words.next(), words.next()) {
            ("sRGB" | "srgb", None, None) => Some(Encoding::Srgb),
            ("linear", None, None) => Some(Encoding::Linear),
            ("gamma", Some(g), None) => {
                g.parse::<f32>().ok().filter(|g| g.is_finite() && *g > 0.0).map(Encoding::Gamma)
            }
            _ => None,
        }
    }

    /// The linear value of an encoded value `x` in [0, 1].
    pub fn decode(self, x: f32) -> f32 {
        match self {
            Encoding::Srgb => srgb_to_linear(x),
            Encoding::Linear => x,
            Encoding::Gamma(g) => x.max(0.0).powf(g),
        }
    }
}

/// The sRGB decoding curve (IEC 61966-2-1): linear below 0.04045, a 2.4 power above.
pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// A linear-RGB image, rows from the top of the file down.
#[derive(Clone, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    texels: Vec<Vec3>,
}

impl std::fmt::Debug for Image {
    // The texels are left out: a 4k map would otherwise fill a log line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Image({}x{})", self.width, self.height)
    }
}

impl Image {
    /// An image from its texels, row-major from the top row. `None` when the count is wrong or
    /// the image is empty.
    pub fn new(width: u32, height: u32, texels: Vec<Vec3>) -> Option<Image> {
        (width > 0 && height > 0 && texels.len() == width as usize * height as usize).then_some(Image {
            width,
            height,
            texels,
        })
    }

    /// Texel (x, y), y counted from the top row; coordinates wrap (repeat).
    pub fn texel(&self, x: i64, y: i64) -> Vec3 {
        let (w, h) = (self.width as i64, self.height as i64);
        self.texels[(y.rem_euclid(h) * w + x.rem_euclid(w)) as usize]
    }

    /// Bilinear lookup at image coordinates `p` ∈ [0, 1]² (x right, y down from the top row),
    /// repeat wrap. A texel's centre, ((i + ½)/w, (j + ½)/h), returns the texel exactly.
    pub fn bilinear(&self, p: Vec2) -> Vec3 {
        self.bilinear_wrapped(p, true, true)
    }

    /// [`Self::bilinear`] for a lat-long map: x repeats (around the pole axis), y clamps at the
    /// top and bottom rows (the poles), so the north pole does not blend in the south.
    pub fn bilinear_latlong(&self, p: Vec2) -> Vec3 {
        self.bilinear_wrapped(p, true, false)
    }

    /// [`Self::bilinear`] clamped to the edge texels on both axes.
    pub fn bilinear_clamped(&self, p: Vec2) -> Vec3 {
        self.bilinear_wrapped(p, false, false)
    }

    fn bilinear_wrapped(&self, p: Vec2, repeat_x: bool, repeat_y: bool) -> Vec3 {
        let (w, h) = (self.width as f32, self.height as f32);
        let clamp = |v: f32, n: f32, repeat: bool| if repeat { v } else { v.clamp(0.0, n - 1.0) };
        let x = clamp(p.x * w - 0.5, w, repeat_x);
        let y = clamp(p.y * h - 0.5, h, repeat_y);
        if !(x.is_finite() && y.is_finite()) {
            return self.texel(0, 0);
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let next = |i: i64, n: u32, repeat: bool| if repeat { i + 1 } else { (i + 1).min(n as i64 - 1) };
        let (x1, y1) = (next(xi, self.width, repeat_x), next(yi, self.height, repeat_y));
        let top = self.texel(xi, yi) * (1.0 - fx) + self.texel(x1, yi) * fx;
        let bottom = self.texel(xi, y1) * (1.0 - fx) + self.texel(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Mean of all texels.
    pub fn average(&self) -> Vec3 {
        self.texels.iter().copied().sum::<Vec3>() / self.texels.len() as f32
    }

    /// Every texel, row-major from the top.
    pub fn texels(&self) -> &[Vec3] {
        &self.texels
    }

    /// Reads an image file by its extension (png, jpg/jpeg, tga, hdr, exr, pfm). `encoding`
    /// decodes integer formats; float formats are linear as stored.
    pub fn read(path: &Path, encoding: Encoding) -> Result<Image, ImageError> {
        let fail = |message: String| ImageError::Read { path: path.display().to_string(), message };
        let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
        let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
        if !meta.is_file() {
            return Err(fail("not a regular file".into()));
        }
        match ext.as_str() {
            "exr" => read_exr(path).map_err(fail),
            "pfm" => {
                let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
                parse_pfm(&bytes).map_err(fail)
            }
            "png" | "jpg" | "jpeg" | "tga" | "hdr" => {
                let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
                decode_with_image(&bytes, &ext, encoding).map_err(fail)
            }
            _ => Err(fail(format!("unsupported image format \".{ext}\" (png, jpg, tga, hdr, exr or pfm expected)"))),
        }
    }
}

/// Largest image accepted, in texels (a 16k × 16k map), so a corrupt header cannot exhaust
/// memory.
pub const MAX_TEXELS: u64 = 1 << 28;

fn checked_size(width: u64, height: u64) -> Result<(), String> {
    checked_size_within(width, height, MAX_TEXELS)
}

fn checked_size_within(width: u64, height: u64, max_texels: u64) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err("the image is empty".into());
    }
    if width.saturating_mul(height) > max_texels {
        return Err(format!("{width}x{height} is larger than the {max_texels} texels allowed"));
    }
    Ok(())
}

impl Image {
    /// Decodes an image held in memory (PNG, JPEG, TGA or HDR; a glTF buffer or data URI):
    /// the format from its magic bytes, else `format_hint` (an extension such as "png"), and at
    /// most `max_texels` texels ([`MAX_TEXELS`] for scenes; less for fuzzing).
    pub fn decode(bytes: &[u8], format_hint: &str, encoding: Encoding, max_texels: u64) -> Result<Image, String> {
        decode_within(bytes, format_hint, encoding, max_texels)
    }
}

impl Image {
    /// The alpha channel of an image held in memory ([`Image::decode`]'s formats), linear, as
    /// grey texels: what a glTF material's `alphaMode` reads. An image without alpha is 1
    /// everywhere.
    pub fn decode_alpha(bytes: &[u8], format_hint: &str, max_texels: u64) -> Result<Image, String> {
        let img = open_within(bytes, format_hint, max_texels)?;
        let (w, h) = (img.width(), img.height());
        let alpha: Vec<Vec3> = img.to_rgba32f().pixels().map(|p| Vec3::splat(p[3])).collect();
        Image::new(w, h, alpha).ok_or_else(|| "the image is empty".to_string())
    }
}

/// Decodes `bytes` with the `image` crate: the format from the magic bytes, else `ext`; at most
/// `max_texels` texels.
fn open_within(bytes: &[u8], ext: &str, max_texels: u64) -> Result<image::DynamicImage, String> {
    use image::ImageDecoder;
    let mut reader =
        image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| e.to_string())?;
    if reader.format().is_none() {
        reader.set_format(image::ImageFormat::from_extension(ext).ok_or("unknown image format")?);
    }
    let decoder = reader.into_decoder().map_err(|e| e.to_string())?;
    let (w, h) = decoder.dimensions();
    checked_size_within(w as u64, h as u64, max_texels)?;
    image::DynamicImage::from_decoder(decoder).map_err(|e| e.to_string())
}

/// PNG, JPEG, TGA and HDR through the `image` crate: integer images are decoded by `encoding`.
/// The format comes from the file's magic bytes, else its extension (TGA has no magic).
fn decode_with_image(bytes: &[u8], ext: &str, encoding: Encoding) -> Result<Image, String> {
    decode_within(bytes, ext, encoding, MAX_TEXELS)
}

fn decode_within(bytes: &[u8], ext: &str, encoding: Encoding, max_texels: u64) -> Result<Image, String> {
    let img = open_within(bytes, ext, max_texels)?;
    let (w, h) = (img.width(), img.height());
    let texels: Vec<Vec3> = match img.color() {
        image::ColorType::Rgb32F | image::ColorType::Rgba32F => {
            img.to_rgb32f().pixels().map(|p| Vec3::new(p[0], p[1], p[2])).collect()
        }
        image::ColorType::L16 | image::ColorType::La16 | image::ColorType::Rgb16 | image::ColorType::Rgba16 => {
            let d = |v: u16| encoding.decode(v as f32 / 65535.0);
            img.to_rgb16().pixels().map(|p| Vec3::new(d(p[0]), d(p[1]), d(p[2]))).collect()
        }
        _ => {
            let lut: Vec<f32> = (0..256).map(|v| encoding.decode(v as f32 / 255.0)).collect();
            img.to_rgb8()
                .pixels()
                .map(|p| Vec3::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]))
                .collect()
        }
    };
    Image::new(w, h, texels).ok_or_else(|| "the image is empty".to_string())
}

/// OpenEXR: the first layer's R, G, B (a single Y channel is read as grey), by the film's reader.
fn read_exr(path: &Path) -> Result<Image, String> {
    let film = crate::film::Film::read_exr(path).map_err(|e| e.to_string())?;
    checked_size(film.width as u64, film.height as u64)?;
    Image::new(film.width, film.height, film.pixels).ok_or_else(|| "the image is empty".to_string())
}

/// Portable float map: `PF` (RGB) or `Pf` (grey), width height, scale (negative: little-endian),
/// then rows from the bottom up.
pub fn parse_pfm(bytes: &[u8]) -> Result<Image, String> {
    let mut fields = Vec::new();
    let mut pos = 0;
    while fields.len() < 4 {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err("truncated PFM header".into());
        }
        fields.push(String::from_utf8_lossy(&bytes[start..pos]).to_string());
    }
    pos += 1; // the single whitespace byte after the scale
    let channels = match fields[0].as_str() {
        "PF" => 3,
        "Pf" => 1,
        other => return Err(format!("not a PFM file (header \"{}\")", irrgrad_math::message::clip(other.as_bytes()))),
    };
    let parse = |s: &str| {
        s.parse::<u64>().map_err(|_| format!("bad PFM size \"{}\"", irrgrad_math::message::clip(s.as_bytes())))
    };
    let (w, h) = (parse(&fields[1])?, parse(&fields[2])?);
    checked_size(w, h)?;
    let scale: f32 = fields[3].parse().map_err(|_| "bad PFM scale".to_string())?;
    let little = scale < 0.0;
    let n = (w * h) as usize * channels;
    let data = bytes.get(pos..pos + n * 4).ok_or_else(|| format!("truncated PFM data ({n} floats expected)"))?;
    let f = |i: usize| {
        let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
        if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let (w, h) = (w as usize, h as usize);
    let mut texels = Vec::with_capacity(w * h);
    for row in (0..h).rev() {
        for x in 0..w {
            let i = (row * w + x) * channels;
            texels.push(if channels == 3 { Vec3::new(f(i), f(i + 1), f(i + 2)) } else { Vec3::splat(f(i)) });
        }
    }
    Image::new(w as u32, h as u32, texels).ok_or_else(|| "the image is empty".to_string())
}
