//! The image being made: an RGB framebuffer plus optional named layers (AOVs), and the EXR/PNG
//! writers. Files are written through [`crate::outfile`]: a temporary name beside the target,
//! renamed into place (devices and FIFOs written directly), so a failure never leaves a
//! half-written output.
use glam::Vec3;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// Writes bytes to a file atomically (the output-file module's, named here beside the other writers).
pub use crate::outfile::write_bytes;
pub use crate::outfile::OutputError;

/// An extra image layer written beside RGB in the EXR (`name.R`, `name.G`, `name.B` or `name.Y`).
#[derive(Clone, Debug, PartialEq)]
pub enum Aov {
    Rgb(Vec<Vec3>),
    Scalar(Vec<f32>),
}

/// A width × height RGB image, row-major from the top-left, with optional layers.
///
/// A film may be a tile of a larger image (`render --crop`): `origin` is its top-left pixel in
/// the full image of `full_size` (OpenEXR's data window inside its display window).
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
    pub layers: Vec<(String, Aov)>,
    /// Top-left pixel of this film in the full image.
    pub origin: (u32, u32),
    /// Size of the full image (equal to `(width, height)` unless this is a tile).
    pub full_size: (u32, u32),
    /// What made the pixels (scene fingerprint, integrator, samples), written as the EXR header
    /// attribute `RENDER_ATTRIBUTE` so that `assemble` can refuse tiles of different renders.
    pub render_info: Option<String>,
}

/// The EXR header attribute that holds [`Film::render_info`].
const RENDER_ATTRIBUTE: &str = "irrgrad.render";

impl Film {
    pub fn new(width: u32, height: u32) -> Film {
        Film::from_pixels(width, height, vec![Vec3::ZERO; (width * height) as usize])
    }

    pub fn from_pixels(width: u32, height: u32, pixels: Vec<Vec3>) -> Film {
        assert_eq!(pixels.len(), (width * height) as usize);
        Film {
            width,
            height,
            pixels,
            layers: Vec::new(),
            origin: (0, 0),
            full_size: (width, height),
            render_info: None,
        }
    }

    /// The pixels (and layers) of `bounds` of this full-size film, as a tile placed in it.
    pub fn cropped(&self, bounds: irrgrad_math::crop::PixelBounds) -> Film {
        let rows = bounds.y0 as usize..bounds.y1 as usize;
        let pick = |len: usize| {
            let w = self.width as usize;
            rows.clone().flat_map(move |y| (bounds.x0 as usize..bounds.x1 as usize).map(move |x| y * w + x)).take(len)
        };
        let n = bounds.pixel_count();
        let mut tile = Film::from_pixels(bounds.width(), bounds.height(), pick(n).map(|i| self.pixels[i]).collect());
        tile.layers = self
            .layers
            .iter()
            .map(|(name, layer)| {
                let layer = match layer {
                    Aov::Rgb(v) => Aov::Rgb(pick(n).map(|i| v[i]).collect()),
                    Aov::Scalar(v) => Aov::Scalar(pick(n).map(|i| v[i]).collect()),
                };
                (name.clone(), layer)
            })
            .collect();
        tile.origin = (bounds.x0, bounds.y0);
        tile.full_size = (self.width, self.height);
        tile.render_info = self.render_info.clone();
        tile
    }

    pub fn pixel(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }

    /// The RGB layer `name`, if present and of the film's size.
    pub fn rgb_layer(&self, name: &str) -> Option<&[Vec3]> {
        self.layers.iter().find_map(|(n, layer)| match layer {
            Aov::Rgb(v) if n == name && v.len() == self.pixels.len() => Some(v.as_slice()),
            _ => None,
        })
    }

    /// The scalar layer `name`, if present and of the film's size.
    pub fn scalar_layer(&self, name: &str) -> Option<&[f32]> {
        self.layers.iter().find_map(|(n, layer)| match layer {
            Aov::Scalar(v) if n == name && v.len() == self.pixels.len() => Some(v.as_slice()),
            _ => None,
        })
    }

    /// Writes float RGB (plus layers) as a scanline, ZIP-compressed OpenEXR file.
    pub fn write_exr(&self, path: &Path) -> Result<(), OutputError> {
        use exr::prelude::*;
        let (w, h) = (self.width as usize, self.height as usize);
        let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
        let mut rgb = |prefix: &str, data: &[Vec3]| {
            for (i, c) in ["R", "G", "B"].iter().enumerate() {
                let name = if prefix.is_empty() { c.to_string() } else { format!("{prefix}.{c}") };
                channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(data.iter().map(|p| p[i]).collect())));
            }
        };
        rgb("", &self.pixels);
        let mut scalars = Vec::new();
        for (name, layer) in &self.layers {
            match layer {
                Aov::Rgb(data) => rgb(name, data),
                Aov::Scalar(data) => scalars.push((format!("{name}.Y"), data.clone())),
            }
        }
        for (name, data) in scalars {
            channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(data)));
        }
        let attributes =
            LayerAttributes { layer_position: Vec2(self.origin.0 as i32, self.origin.1 as i32), ..Default::default() };
        let layer =
            Layer::new((w, h), attributes, Encoding::SMALL_LOSSLESS, AnyChannels::sort(SmallVec::from_vec(channels)));
        let full = IntegerBounds::new((0, 0), (self.full_size.0 as usize, self.full_size.1 as usize));
        let mut header = ImageAttributes::new(full);
        // One attribute only: the writer emits `other` in hash-map order, so a second one would
        // make the file's bytes differ between runs.
        if let Some(info) = self.render_info.as_deref().and_then(Text::new_or_none) {
            header.other.insert(Text::from(RENDER_ATTRIBUTE), AttributeValue::Text(info));
        }
        let image = Image::new(header, layer);
        write_atomically(path, |file| {
            // A regular (temporary) file is written in place; a device or FIFO cannot seek back
            // to fill in the offset table, so the file is encoded in memory first.
            if file.metadata().is_ok_and(|m| m.is_file()) {
                image.write().to_buffered(file).map_err(|e| e.to_string())
            } else {
                let mut bytes = std::io::Cursor::new(Vec::new());
                image.write().to_buffered(&mut bytes).map_err(|e| e.to_string())?;
                file.write_all(bytes.get_ref()).map_err(|e| e.to_string())
            }
        })
    }

    /// Writes an 8-bit sRGB PNG preview (values clamped to [0, 1]).
    pub fn write_png(&self, path: &Path) -> Result<(), OutputError> {
        write_png_rgb(path, self.width, self.height, &srgb_bytes(&self.pixels))
    }

    /// Reads an EXR's first layer with every channel: `R`, `G`, `B` become the pixels (a lone `Y`
    /// becomes grey), `name.R/G/B` an RGB layer and `name.Y` a scalar layer (as
    /// [`Film::write_exr`] writes them). Other channels are ignored.
    pub fn read_exr(path: &Path) -> Result<Film, OutputError> {
        use exr::prelude::*;
        let err = |message: String| OutputError::Read { path: path.display().to_string(), message };
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_file(path)
            .map_err(|e| err(e.to_string()))?;
        let layer = image.layer_data;
        let (w, h) = (layer.size.width(), layer.size.height());
        let display = image.attributes.display_window;
        let position = layer.attributes.layer_position - display.position;
        // A single-part file's own attributes are read as the layer's.
        let key = Text::from(RENDER_ATTRIBUTE);
        let render_info = match image.attributes.other.get(&key).or_else(|| layer.attributes.other.get(&key)) {
            Some(AttributeValue::Text(t)) => Some(t.to_string()),
            _ => None,
        };
        let n = w * h;
        // prefix -> channel suffix -> values
        let mut groups: BTreeMap<String, BTreeMap<String, Vec<f32>>> = BTreeMap::new();
        for ch in layer.channel_data.list.iter() {
            let name = ch.name.to_string();
            let (prefix, suffix) = match name.rsplit_once('.') {
                Some((p, s)) => (p.to_string(), s.to_string()),
                None => (String::new(), name.clone()),
            };
            let values: Vec<f32> = ch.sample_data.values_as_f32().collect();
            if values.len() == n {
                groups.entry(prefix).or_default().insert(suffix, values);
            }
        }
        let rgb = |g: &BTreeMap<String, Vec<f32>>| -> Option<Vec<Vec3>> {
            let (r, gr, b) = (g.get("R")?, g.get("G")?, g.get("B")?);
            Some((0..n).map(|i| Vec3::new(r[i], gr[i], b[i])).collect())
        };
        let base = groups.remove("").unwrap_or_default();
        let pixels = rgb(&base)
            .or_else(|| base.get("Y").map(|y| y.iter().map(|&v| Vec3::splat(v)).collect()))
            .ok_or_else(|| err("no R, G, B (or Y) channels".into()))?;
        let mut film = Film::from_pixels(w as u32, h as u32, pixels);
        let inside = position.x() >= 0
            && position.y() >= 0
            && position.x() as usize + w <= display.size.width()
            && position.y() as usize + h <= display.size.height();
        if !inside {
            return Err(err(format!(
                "the data window ({w}x{h} at {}, {}) is not inside the display window ({}x{})",
                position.x(),
                position.y(),
                display.size.width(),
                display.size.height()
            )));
        }
        film.origin = (position.x() as u32, position.y() as u32);
        film.full_size = (display.size.width() as u32, display.size.height() as u32);
        film.render_info = render_info;
        for (prefix, g) in &groups {
            if let Some(v) = rgb(g) {
                film.layers.push((prefix.clone(), Aov::Rgb(v)));
            } else if let Some(y) = g.get("Y") {
                film.layers.push((prefix.clone(), Aov::Scalar(y.clone())));
            }
        }
        Ok(film)
    }
}

/// Linear RGB pixels → 8-bit sRGB bytes (clamped to [0, 1]), three per pixel.
pub fn srgb_bytes(pixels: &[Vec3]) -> Vec<u8> {
    pixels.iter().flat_map(|p| p.to_array().map(srgb_encode)).collect()
}

/// Linear [0,1] → 8-bit sRGB (the sRGB transfer curve).
fn srgb_encode(linear: f32) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// Writes 8-bit RGB bytes as a PNG file, atomically.
pub fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), OutputError> {
    write_atomically(path, |file| {
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(rgb).map_err(|e| e.to_string())?;
        // `finish` flushes the buffer, so a full disk is reported here, not lost on drop.
        writer.finish().map_err(|e| e.to_string())
    })
}

/// Runs `write` on an open output file and puts it in place: a temporary file beside `path`
/// renamed over it, or for a device or FIFO the path itself (see [`crate::outfile::write_with`]).
/// On failure `path` is left as it was.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> Result<(), String>,
) -> Result<(), OutputError> {
    crate::outfile::write_with(path, write)
}
