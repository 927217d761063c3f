//! Image comparisons of irrgrad's renders against recorded references (Mitsuba 3's EXRs).
use std::path::Path;

/// Linear RGB pixels of an EXR's first layer: (width, height, pixels row by row).
pub fn read_rgb(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), res.height(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, _, px), pos, (r, g, b, _): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = [r, g, b],
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    image.layer_data.channel_data.pixels
}

/// Rec. 709 luminance.
pub fn luminance(p: [f32; 3]) -> f64 {
    0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
}

/// How an image compares with a reference.
#[derive(Clone, Copy, Debug)]
pub struct Comparison {
    /// Mean luminance over the reference's.
    pub ratio: f64,
    /// Mean over pixels of |L − L_ref| / max(L_ref, 0.01 · mean L_ref).
    pub mare: f64,
    /// The same with the image mirrored left to right (large unless the scene is symmetric).
    pub mirrored: f64,
}

/// Compares `ours` with `reference` (same size).
pub fn compare(ours: &Path, reference: &Path) -> Comparison {
    let (w, h, a) = read_rgb(ours);
    let (w2, h2, b) = read_rgb(reference);
    assert_eq!((w, h), (w2, h2), "{} against {}", ours.display(), reference.display());
    let mean = |v: &[[f32; 3]]| v.iter().map(|&p| luminance(p)).sum::<f64>() / v.len() as f64;
    let floor = 0.01 * mean(&b);
    let mare = |mirror: bool| {
        let mut sum = 0.0;
        for y in 0..h {
            for x in 0..w {
                let xa = if mirror { w - 1 - x } else { x };
                let (la, lb) = (luminance(a[y * w + xa]), luminance(b[y * w + x]));
                sum += (la - lb).abs() / lb.max(floor);
            }
        }
        sum / (w * h) as f64
    };
    Comparison { ratio: mean(&a) / mean(&b), mare: mare(false), mirrored: mare(true) }
}
