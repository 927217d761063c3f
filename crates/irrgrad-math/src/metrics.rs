//! Image error metrics against a reference, and false-colour error maps.
//!
//! All metrics average over pixels and the three channels. The relative ones add `EPSILON` to
//! the reference in the denominator, so black reference pixels do not dominate (the usual
//! choice in rendering papers: relMSE = mean((x − r)² / (r² + ε)), ε = 0.01).
use glam::Vec3;
use serde::Serialize;

/// Added to the reference in relative metrics.
pub const EPSILON: f32 = 0.01;

/// Errors of one image against a reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ErrorMetrics {
    pub rmse: f64,
    /// Relative mean squared error: mean((x − r)² / (r² + ε)).
    pub rel_mse: f64,
    /// Mean absolute relative error: mean(|x − r| / (r + ε)).
    pub mean_abs_rel: f64,
    /// Largest absolute error of any channel.
    pub max_abs: f64,
}

/// Rec. 709 luminance of a linear RGB colour.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Compares `image` with `reference` (same size), optionally over a pixel mask.
pub fn compare(image: &[Vec3], reference: &[Vec3], mask: Option<&[bool]>) -> ErrorMetrics {
    assert_eq!(image.len(), reference.len(), "images differ in size");
    let (mut se, mut rel_se, mut abs_rel, mut max_abs, mut n) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
    for (i, (x, r)) in image.iter().zip(reference).enumerate() {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        for c in 0..3 {
            let (x, r) = (x[c] as f64, r[c] as f64);
            let d = x - r;
            se += d * d;
            rel_se += d * d / (r * r + EPSILON as f64);
            abs_rel += d.abs() / (r.abs() + EPSILON as f64);
            max_abs = max_abs.max(d.abs());
        }
        n += 3;
    }
    if n == 0 {
        return ErrorMetrics::default();
    }
    let n = n as f64;
    ErrorMetrics { rmse: (se / n).sqrt(), rel_mse: rel_se / n, mean_abs_rel: abs_rel / n, max_abs }
}

/// Per-pixel relative error |x − r| / (r + ε), averaged over channels.
pub fn relative_error_map(image: &[Vec3], reference: &[Vec3]) -> Vec<f32> {
    image
        .iter()
        .zip(reference)
        .map(|(x, r)| ((*x - *r).abs() / (r.abs() + Vec3::splat(EPSILON))).element_sum() / 3.0)
        .collect()
}

/// A false-colour heat map (black → blue → red → yellow → white) of `values / scale`, as 8-bit RGB.
pub fn heat_map(values: &[f32], scale: f32) -> Vec<u8> {
    const STOPS: [[f32; 3]; 5] = [[0.0, 0.0, 0.0], [0.1, 0.2, 0.9], [0.9, 0.1, 0.1], [1.0, 0.9, 0.1], [1.0, 1.0, 1.0]];
    values
        .iter()
        .flat_map(|&v| {
            let t = if scale > 0.0 && v.is_finite() { (v / scale).clamp(0.0, 1.0) } else { 0.0 } * 4.0;
            let i = (t.floor() as usize).min(3);
            let f = t - i as f32;
            let (a, b) = (STOPS[i], STOPS[i + 1]);
            [0, 1, 2].map(|c| ((a[c] + (b[c] - a[c]) * f) * 255.0 + 0.5) as u8)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_known_differences() {
        let r = vec![Vec3::splat(1.0), Vec3::splat(0.0)];
        let x = vec![Vec3::splat(1.5), Vec3::splat(0.0)];
        let m = compare(&x, &r, None);
        assert!((m.rmse - (0.125f64).sqrt()).abs() < 1e-9, "{m:?}");
        assert!((m.max_abs - 0.5).abs() < 1e-9);
        assert!((m.mean_abs_rel - 0.5 * 0.5 / 1.01).abs() < 1e-6);
        assert!((m.rel_mse - 0.5 * 0.25 / 1.01).abs() < 1e-6);
        let masked = compare(&x, &r, Some(&[false, true]));
        assert_eq!(masked.rmse, 0.0);
        assert_eq!(compare(&r, &r, None), ErrorMetrics::default());
    }

    #[test]
    fn heat_map_ends() {
        assert_eq!(heat_map(&[0.0, 1.0, 5.0], 1.0), vec![0, 0, 0, 255, 255, 255, 255, 255, 255]);
    }
}
