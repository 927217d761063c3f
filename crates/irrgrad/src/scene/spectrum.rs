//! Spectra to linear sRGB: wavelength/value lists and black bodies, integrated against the CIE
//! 1931 colour-matching functions.
//!
//! A spectrum given as `wavelength:value` pairs is linear between its samples and zero outside
//! them. Its CIE XYZ is X = ∫ x̄(λ) s(λ) w(λ) dλ / ∫ ȳ(λ) w(λ) dλ (and so on) over 360–830 nm,
//! where the weight w is 1 for emission and the CIE D65 illuminant for reflectance, so that a
//! flat reflectance of 1 is D65 white, sRGB (1, 1, 1), and a flat emission of 1 has luminance 1
//! (Wyszecki & Stiles, *Color Science*, 2nd ed., §3.3). XYZ goes to linear sRGB (Rec. 709
//! primaries, D65 white) by IEC 61966-2-1's matrix. This is what Mitsuba 3's RGB variants do
//! when they read such a spectrum (`spectrum_list_to_srgb`).
use glam::Vec3;

/// First wavelength of [`CIE_D65`], nm.
pub const CIE_MIN_NM: f64 = 360.0;
/// Last wavelength of [`CIE_D65`], nm.
pub const CIE_MAX_NM: f64 = 830.0;
/// Spacing of [`CIE_D65`]'s rows, nm.
pub const CIE_STEP_NM: f64 = 5.0;
/// Integration step, nm.
const STEP_NM: f64 = 1.0;

/// x̄, ȳ, z̄ of the CIE 1931 2° standard observer and the CIE D65 illuminant's relative power
/// (100 at 560 nm), every 5 nm from 360 to 830 nm. Source: CIE 015:2004, *Colorimetry*, Tables
/// T.1 and T.4, as distributed by the Colour & Vision Research Laboratory (cvrl.org,
/// `ciexyz31.csv` sampled at 5 nm, and `Illuminantd65.csv`), to 7 significant digits.
#[rustfmt::skip]
pub const CIE_D65: [[f64; 4]; 95] = [
    [0.0001299, 3.917e-6, 0.0006061, 46.6383],
    [0.0002321, 6.965e-6, 0.001086, 49.3637],
    [0.0004149, 1.239e-5, 0.001946, 52.0891],
    [0.0007416, 2.202e-5, 0.003486, 51.0323],
    [0.001368, 3.9e-5, 0.006450001, 49.9755],
    [0.002236, 6.4e-5, 0.01054999, 52.3118],
    [0.004243, 0.00012, 0.02005001, 54.6482],
    [0.00765, 0.000217, 0.03621, 68.7015],
    [0.01431, 0.000396, 0.06785001, 82.7549],
    [0.02319, 0.00064, 0.1102, 87.1204],
    [0.04351, 0.00121, 0.2074, 91.486],
    [0.07763, 0.00218, 0.3713, 92.4589],
    [0.13438, 0.004, 0.6456, 93.4318],
    [0.21477, 0.0073, 1.03905, 90.057],
    [0.2839, 0.0116, 1.3856, 86.6823],
    [0.3285, 0.01684, 1.62296, 95.7736],
    [0.34828, 0.023, 1.74706, 104.865],
    [0.34806, 0.0298, 1.7826, 110.936],
    [0.3362, 0.038, 1.77211, 117.008],
    [0.3187, 0.048, 1.7441, 117.41],
    [0.2908, 0.06, 1.6692, 117.812],
    [0.2511, 0.0739, 1.5281, 116.336],
    [0.19536, 0.09098, 1.28764, 114.861],
    [0.1421, 0.1126, 1.0419, 115.392],
    [0.09564, 0.13902, 0.8129501, 115.923],
    [0.05795001, 0.1693, 0.6162, 112.367],
    [0.03201, 0.20802, 0.46518, 108.811],
    [0.0147, 0.2586, 0.3533, 109.082],
    [0.0049, 0.323, 0.272, 109.354],
    [0.0024, 0.4073, 0.2123, 108.578],
    [0.0093, 0.503, 0.1582, 107.802],
    [0.0291, 0.6082, 0.1117, 106.296],
    [0.06327, 0.71, 0.07824999, 104.79],
    [0.1096, 0.7932, 0.05725001, 106.239],
    [0.1655, 0.862, 0.04216, 107.689],
    [0.2257499, 0.9148501, 0.02984, 106.047],
    [0.2904, 0.954, 0.0203, 104.405],
    [0.3597, 0.9803, 0.0134, 104.225],
    [0.4334499, 0.9949501, 0.008749999, 104.046],
    [0.5120501, 1.0, 0.005749999, 102.023],
    [0.5945, 0.995, 0.0039, 100.0],
    [0.6784, 0.9786, 0.002749999, 98.1671],
    [0.7621, 0.952, 0.0021, 96.3342],
    [0.8425, 0.9154, 0.0018, 96.0611],
    [0.9163, 0.87, 0.001650001, 95.788],
    [0.9786, 0.8163, 0.0014, 92.2368],
    [1.0263, 0.757, 0.0011, 88.6856],
    [1.0567, 0.6949, 0.001, 89.3459],
    [1.0622, 0.631, 0.0008, 90.0062],
    [1.0456, 0.5668, 0.0006, 89.8026],
    [1.0026, 0.503, 0.00034, 89.5991],
    [0.9384, 0.4412, 0.00024, 88.6489],
    [0.8544499, 0.381, 0.00019, 87.6987],
    [0.7514, 0.321, 0.0001, 85.4936],
    [0.6424, 0.265, 4.999999e-5, 83.2886],
    [0.5419, 0.217, 3e-5, 83.4939],
    [0.4479, 0.175, 2e-5, 83.6992],
    [0.3608, 0.1382, 1e-5, 81.863],
    [0.2835, 0.107, 0.0, 80.0268],
    [0.2187, 0.0816, 0.0, 80.1207],
    [0.1649, 0.061, 0.0, 80.2146],
    [0.1212, 0.04458, 0.0, 81.2462],
    [0.0874, 0.032, 0.0, 82.2778],
    [0.0636, 0.0232, 0.0, 80.281],
    [0.04677, 0.017, 0.0, 78.2842],
    [0.0329, 0.01192, 0.0, 74.0027],
    [0.0227, 0.00821, 0.0, 69.7213],
    [0.01584, 0.005723, 0.0, 70.6652],
    [0.01135916, 0.004102, 0.0, 71.6091],
    [0.008110916, 0.002929, 0.0, 72.979],
    [0.005790346, 0.002091, 0.0, 74.349],
    [0.004109457, 0.001484, 0.0, 67.9765],
    [0.002899327, 0.001047, 0.0, 61.604],
    [0.00204919, 0.00074, 0.0, 65.7448],
    [0.001439971, 0.00052, 0.0, 69.8856],
    [0.0009999493, 0.0003611, 0.0, 72.4863],
    [0.0006900786, 0.0002492, 0.0, 75.087],
    [0.0004760213, 0.0001719, 0.0, 69.3398],
    [0.0003323011, 0.00012, 0.0, 63.5927],
    [0.0002348261, 8.48e-5, 0.0, 55.0054],
    [0.0001661505, 6e-5, 0.0, 46.4182],
    [0.000117413, 4.24e-5, 0.0, 56.6118],
    [8.307527e-5, 3e-5, 0.0, 66.8054],
    [5.870652e-5, 2.12e-5, 0.0, 65.0941],
    [4.150994e-5, 1.499e-5, 0.0, 63.3828],
    [2.935326e-5, 1.06e-5, 0.0, 63.8434],
    [2.067383e-5, 7.4657e-6, 0.0, 64.304],
    [1.455977e-5, 5.2578e-6, 0.0, 61.8779],
    [1.025398e-5, 3.7029e-6, 0.0, 59.4519],
    [7.221456e-6, 2.6078e-6, 0.0, 55.7054],
    [5.085868e-6, 1.8366e-6, 0.0, 51.959],
    [3.581652e-6, 1.2934e-6, 0.0, 54.6998],
    [2.522525e-6, 9.1093e-7, 0.0, 57.4406],
    [1.776509e-6, 6.4153e-7, 0.0, 58.8765],
    [1.251141e-6, 4.5181e-7, 0.0, 60.3125],
];

/// Converts CIE XYZ to linear sRGB (IEC 61966-2-1:1999, the XYZ → RGB matrix).
pub fn xyz_to_srgb(x: f64, y: f64, z: f64) -> Vec3 {
    Vec3::new(
        (3.2404542 * x - 1.5371385 * y - 0.4985314 * z) as f32,
        (-0.9692660 * x + 1.8760108 * y + 0.0415560 * z) as f32,
        (0.0556434 * x - 0.2040259 * y + 1.0572252 * z) as f32,
    )
}

/// The table's row (x̄, ȳ, z̄, D65) at `nm`, linear between rows, zero outside the table.
fn cie_at(nm: f64) -> [f64; 4] {
    if !(CIE_MIN_NM..=CIE_MAX_NM).contains(&nm) {
        return [0.0; 4];
    }
    let t = (nm - CIE_MIN_NM) / CIE_STEP_NM;
    let i = (t as usize).min(CIE_D65.len() - 2);
    let f = t - i as f64;
    std::array::from_fn(|k| CIE_D65[i][k] * (1.0 - f) + CIE_D65[i + 1][k] * f)
}

/// What a spectrum describes: it decides the weight w and the clamping.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectrumUse {
    /// Emitted radiance or intensity: w = 1; negative channels are clamped to 0.
    Emission,
    /// A reflectance or transmittance: w = D65; channels are clamped to [0, 1].
    Reflectance,
}

/// A spectrum's linear sRGB colour, and whether it had to be clamped into range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrumColour {
    pub rgb: Vec3,
    pub clamped: bool,
}

/// sRGB of the function `s` (per nm) over 360–830 nm, for `usage` (see the module comment).
pub fn function_to_srgb(s: impl Fn(f64) -> f64, usage: SpectrumUse) -> SpectrumColour {
    let steps = ((CIE_MAX_NM - CIE_MIN_NM) / STEP_NM) as usize;
    let (mut xyz, mut norm) = ([0.0f64; 3], 0.0f64);
    for i in 0..=steps {
        let nm = CIE_MIN_NM + i as f64 * STEP_NM;
        // Trapezoidal rule: the end points count half.
        let h = if i == 0 || i == steps { 0.5 } else { 1.0 };
        let [x, y, z, d65] = cie_at(nm);
        let w = h * if usage == SpectrumUse::Reflectance { d65 } else { 1.0 };
        let v = s(nm);
        xyz[0] += x * v * w;
        xyz[1] += y * v * w;
        xyz[2] += z * v * w;
        norm += y * w;
    }
    let rgb = xyz_to_srgb(xyz[0] / norm, xyz[1] / norm, xyz[2] / norm);
    let (lo, hi) = match usage {
        SpectrumUse::Emission => (0.0, f32::INFINITY),
        SpectrumUse::Reflectance => (0.0, 1.0),
    };
    let clamped_rgb = rgb.clamp(Vec3::splat(lo), Vec3::splat(hi));
    SpectrumColour { rgb: clamped_rgb, clamped: clamped_rgb != rgb }
}

/// One sample of a tabulated spectrum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpectrumSample {
    pub nm: f64,
    pub value: f64,
}

/// sRGB of a spectrum tabulated at increasing wavelengths (linear between samples, zero outside
/// them). `samples` must be non-empty and sorted by wavelength.
pub fn samples_to_srgb(samples: &[SpectrumSample], usage: SpectrumUse) -> SpectrumColour {
    let value = |nm: f64| -> f64 {
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else { return 0.0 };
        if nm < first.nm || nm > last.nm {
            return 0.0;
        }
        let i = samples.partition_point(|s| s.nm <= nm).clamp(1, samples.len()) - 1;
        match samples.get(i + 1) {
            Some(b) if b.nm > samples[i].nm => {
                let a = samples[i];
                a.value + (b.value - a.value) * (nm - a.nm) / (b.nm - a.nm)
            }
            _ => samples[i].value,
        }
    };
    function_to_srgb(value, usage)
}

/// Planck's law: a black body's spectral radiance at `nm` for `kelvin`, in W m⁻² sr⁻¹ nm⁻¹,
/// B(λ, T) = 2hc² / λ⁵ / (exp(hc / (λ k T)) − 1) (CODATA 2014 constants, as Mitsuba 3 uses).
pub fn planck(nm: f64, kelvin: f64) -> f64 {
    const H: f64 = 6.62607004e-34;
    const C: f64 = 2.99792458e8;
    const K: f64 = 1.38064852e-23;
    let lambda = nm * 1e-9;
    // Per metre of wavelength, times 1e-9 for per nanometre.
    1e-9 * 2.0 * H * C * C / lambda.powi(5) / ((H * C / (lambda * K * kelvin)).exp_m1())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_reflectance_is_white_and_flat_emission_has_unit_luminance() {
        let white = samples_to_srgb(
            &[SpectrumSample { nm: 360.0, value: 1.0 }, SpectrumSample { nm: 830.0, value: 1.0 }],
            SpectrumUse::Reflectance,
        );
        assert!((white.rgb - Vec3::ONE).abs().max_element() < 0.01, "{:?}", white.rgb);
        let e = function_to_srgb(|_| 1.0, SpectrumUse::Emission).rgb;
        let y = 0.2126 * e.x + 0.7152 * e.y + 0.0722 * e.z;
        assert!((y - 1.0).abs() < 1e-3, "{e:?}");
    }

    #[test]
    fn black_bodies_redden_as_they_cool() {
        let hot = function_to_srgb(|nm| planck(nm, 9000.0), SpectrumUse::Emission).rgb;
        let cool = function_to_srgb(|nm| planck(nm, 2000.0), SpectrumUse::Emission).rgb;
        assert!(hot.z > hot.x && cool.x > cool.z, "{hot:?} {cool:?}");
    }
}
