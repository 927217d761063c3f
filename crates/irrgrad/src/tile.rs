//! Parts of an image: the pixel bounds of a crop (pbrt's `cropwindow` and `pixelbounds`) and
//! the assembly of tiles rendered apart — on other cores or machines — into one frame.
//!
//! A tile's camera samples are those of the full image (every random number is keyed by the
//! full image's pixel index), so path-traced tiles assembled are the full render, bit for bit.
use crate::film::{Aov, Film, OutputError};
pub use irrgrad_math::crop::{parse_four, resolve, CropError, PixelBounds};
use std::path::{Path, PathBuf};

/// Errors of crops and of assembling tiles.
#[derive(Debug, thiserror::Error)]
pub enum TileError {
    /// A crop that selects no pixel or lies outside the image.
    #[error(transparent)]
    Crop(#[from] CropError),
    /// A tile that does not fit with the others.
    #[error("{path}: {message}")]
    Tile { path: String, message: String },
    #[error("assemble: {0}")]
    Coverage(String),
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// The layer names and kinds of a film, to check that tiles agree.
fn layer_shape(film: &Film) -> Vec<(String, bool)> {
    film.layers.iter().map(|(n, l)| (n.clone(), matches!(l, Aov::Rgb(_)))).collect()
}

/// Reads `tiles` (EXR files written by `render --crop`) and puts them together: they must agree
/// on the full image's size, their layers and what rendered them (scene, integrator, samples:
/// the files' `irrgrad.render` attribute), and cover every pixel exactly once.
pub fn assemble(tiles: &[PathBuf]) -> Result<Film, TileError> {
    let Some(first_path) = tiles.first() else {
        return Err(TileError::Coverage("no tiles given".into()));
    };
    let first = Film::read_exr(first_path)?;
    let (w, h) = first.full_size;
    let mut frame = Film::from_pixels(w, h, vec![glam::Vec3::ZERO; w as usize * h as usize]);
    frame.render_info = first.render_info.clone();
    frame.layers = first
        .layers
        .iter()
        .map(|(n, l)| {
            let empty = match l {
                Aov::Rgb(_) => Aov::Rgb(vec![glam::Vec3::ZERO; frame.pixels.len()]),
                Aov::Scalar(_) => Aov::Scalar(vec![0.0; frame.pixels.len()]),
            };
            (n.clone(), empty)
        })
        .collect();
    // Which tile (by index) filled each pixel.
    let mut owner: Vec<Option<usize>> = vec![None; frame.pixels.len()];
    for (k, path) in tiles.iter().enumerate() {
        let tile = if k == 0 { first.clone() } else { Film::read_exr(path)? };
        let fail = |message: String| TileError::Tile { path: path.display().to_string(), message };
        if tile.full_size != first.full_size {
            return Err(fail(format!(
                "a tile of a {}x{} image, but {} is of a {w}x{h} image",
                tile.full_size.0,
                tile.full_size.1,
                first_path.display()
            )));
        }
        if layer_shape(&tile) != layer_shape(&first) {
            let names = |f: &Film| f.layers.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ");
            return Err(fail(format!(
                "layers [{}] differ from {}'s [{}]",
                names(&tile),
                first_path.display(),
                names(&first)
            )));
        }
        if tile.render_info != first.render_info {
            let show = |i: &Option<String>| i.clone().unwrap_or_else(|| "none".into());
            return Err(fail(format!(
                "rendered as \"{}\", but {} as \"{}\"; tiles must come from one scene and the same settings",
                show(&tile.render_info),
                first_path.display(),
                show(&first.render_info)
            )));
        }
        let (ox, oy) = tile.origin;
        for ty in 0..tile.height {
            for tx in 0..tile.width {
                let (x, y) = (ox + tx, oy + ty);
                let (src, dst) = ((ty * tile.width + tx) as usize, (y * w + x) as usize);
                if let Some(other) = owner[dst] {
                    return Err(fail(format!(
                        "pixel ({x}, {y}) is also in {}; tiles must not overlap",
                        tiles[other].display()
                    )));
                }
                owner[dst] = Some(k);
                frame.pixels[dst] = tile.pixels[src];
                for ((_, into), (_, from)) in frame.layers.iter_mut().zip(&tile.layers) {
                    match (into, from) {
                        (Aov::Rgb(a), Aov::Rgb(b)) => a[dst] = b[src],
                        (Aov::Scalar(a), Aov::Scalar(b)) => a[dst] = b[src],
                        _ => {}
                    }
                }
            }
        }
    }
    let missing = owner.iter().filter(|o| o.is_none()).count();
    if let Some(i) = owner.iter().position(Option::is_none) {
        return Err(TileError::Coverage(format!(
            "{missing} of {} pixels are in no tile, the first at ({}, {})",
            owner.len(),
            i as u32 % w,
            i as u32 / w
        )));
    }
    Ok(frame)
}

/// [`assemble`] and write the frame to `output` (EXR) and optionally a PNG preview. Refuses an
/// output that is one of the tiles.
pub fn assemble_to(tiles: &[PathBuf], output: &Path, png: Option<&Path>) -> Result<Film, TileError> {
    let mut outputs = vec![("-o", output)];
    outputs.extend(png.map(|p| ("--png", p)));
    crate::outfile::check_outputs(&outputs, tiles)?;
    crate::outfile::check_extension("-o", output, "exr", "OpenEXR", "")?;
    let frame = assemble(tiles)?;
    frame.write_exr(output)?;
    if let Some(png) = png {
        frame.write_png(png)?;
    }
    Ok(frame)
}
