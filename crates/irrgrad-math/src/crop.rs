//! Crops: the part of an image a scene file or the command line asks for (pbrt's `cropwindow`
//! and `pixelbounds`), resolved to pixel bounds once the resolution is known.

/// A crop that selects no pixel or lies outside the image.
#[derive(Debug, thiserror::Error)]
pub enum CropError {
    #[error("{0}")]
    Bounds(String),
}

/// Part of the image to render, as a scene file or the command line says it; resolved to
/// pixels by [`resolve`] once the resolution is known.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum CropRequest {
    /// pbrt's `cropwindow` [x0 x1 y0 y1]: fractions of the image.
    Window([f64; 4]),
    /// pbrt-v4's `pixelbounds` [x0 x1 y0 y1]: pixel indices, half-open.
    Pixels([f64; 4]),
}

/// A half-open rectangle of pixels [x0, x1) × [y0, y1) of the full image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelBounds {
    pub x0: u32,
    pub x1: u32,
    pub y0: u32,
    pub y1: u32,
}

impl PixelBounds {
    /// Every pixel of a `width` × `height` image.
    pub fn full(width: u32, height: u32) -> PixelBounds {
        PixelBounds { x0: 0, x1: width, y0: 0, y1: height }
    }
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    pub fn pixel_count(&self) -> usize {
        self.width() as usize * self.height() as usize
    }
    pub fn contains(&self, x: u32, y: u32) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&y)
    }
    /// Whether these are all the pixels of a `width` × `height` image.
    pub fn is_full(&self, width: u32, height: u32) -> bool {
        *self == PixelBounds::full(width, height)
    }
}

impl std::fmt::Display for PixelBounds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "x {}..{}, y {}..{}", self.x0, self.x1, self.y0, self.y1)
    }
}

/// The pixels a crop request selects in a `width` × `height` image.
///
/// A crop window [x0, x1, y0, y1] in fractions of the image selects the pixels from
/// ⌈x0·width⌉ to ⌈x1·width⌉ (exclusive), likewise in y — pbrt-v3's `Film` rule, so windows
/// that share an edge share no pixel and windows that tile [0, 1]² cover every pixel once.
/// Pixel bounds [x0, x1, y0, y1] are pbrt-v4's `pixelbounds`: pixel indices, half-open.
pub fn resolve(crop: &CropRequest, width: u32, height: u32) -> Result<PixelBounds, CropError> {
    let bad = |m: String| Err(CropError::Bounds(m));
    let bounds = match *crop {
        CropRequest::Window([x0, x1, y0, y1]) => {
            let ok = |a: f64, b: f64| (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) && a < b;
            if !(ok(x0, x1) && ok(y0, y1)) {
                return bad(format!(
                    "crop window [{x0} {x1} {y0} {y1}]: each of x0 < x1 and y0 < y1 must lie in [0, 1]"
                ));
            }
            let at = |f: f64, n: u32| (f * n as f64).ceil() as u32;
            PixelBounds { x0: at(x0, width), x1: at(x1, width), y0: at(y0, height), y1: at(y1, height) }
        }
        CropRequest::Pixels([x0, x1, y0, y1]) => {
            let whole = [x0, x1, y0, y1].iter().all(|v| v.fract() == 0.0 && *v >= 0.0);
            if !whole || x0 >= x1 || y0 >= y1 || x1 > width as f64 || y1 > height as f64 {
                return bad(format!(
                    "pixel bounds [{x0} {x1} {y0} {y1}]: need whole numbers with x0 < x1 <= {width} and y0 < y1 <= {height}"
                ));
            }
            PixelBounds { x0: x0 as u32, x1: x1 as u32, y0: y0 as u32, y1: y1 as u32 }
        }
    };
    if bounds.pixel_count() == 0 {
        return bad(format!("the crop selects no pixel of the {width}x{height} image ({bounds})"));
    }
    Ok(bounds)
}

/// Parses four comma-separated numbers `x0,x1,y0,y1` (a `--crop` or `--pixel-bounds` value).
pub fn parse_four(flag: &str, text: &str) -> Result<[f64; 4], CropError> {
    let values: Vec<f64> =
        text.split(',').map(|v| v.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| {
            CropError::Bounds(format!("{flag} {text}: expected four comma-separated numbers x0,x1,y0,y1"))
        })?;
    match values[..] {
        [a, b, c, d] if values.iter().all(|v| v.is_finite()) => Ok([a, b, c, d]),
        _ => Err(CropError::Bounds(format!("{flag} {text}: expected four comma-separated numbers x0,x1,y0,y1"))),
    }
}
