//! The film's clamp of bright camera samples (docs/rendering.md, "Clamping bright samples"):
//! pbrt-v4's `maxcomponentvalue` (its RGB films scale a sample's RGB down so that its largest
//! component is at most the limit) and pbrt-v3's `maxsampleluminance` (its film scales a sample
//! down so that its luminance is at most the limit). A clamp trades a bias, darker highlights,
//! for the fireflies of rare bright paths. It acts on each camera sample's radiance, after the
//! film's exposure, before the sample is weighed into its pixel.
use glam::Vec3;
use irrgrad_math::metrics::luminance;

/// The limits a scene's film sets on a camera sample's radiance; both infinite (no clamp) by
/// default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleClamp {
    /// The largest RGB component a sample may have (pbrt-v4 `maxcomponentvalue`).
    pub max_component: f32,
    /// The largest luminance a sample may have (pbrt-v3 `maxsampleluminance`).
    pub max_luminance: f32,
}

impl Default for SampleClamp {
    fn default() -> Self {
        SampleClamp { max_component: f32::INFINITY, max_luminance: f32::INFINITY }
    }
}

impl SampleClamp {
    /// Whether no sample is ever changed.
    pub fn is_off(&self) -> bool {
        self.max_component == f32::INFINITY && self.max_luminance == f32::INFINITY
    }

    /// What a sample of radiance `radiance` is multiplied by: 1 within the limits, else the
    /// largest factor (< 1) that brings it within both. A sample that is not finite is left as
    /// it is.
    pub fn factor(&self, radiance: Vec3) -> f32 {
        if !radiance.is_finite() {
            return 1.0;
        }
        let mut f = 1.0;
        let largest = radiance.max_element();
        if largest > self.max_component {
            f = self.max_component / largest;
        }
        let y = luminance(radiance) * f;
        if y > self.max_luminance {
            f *= self.max_luminance / y;
        }
        f
    }

    /// `radiance` within the limits.
    pub fn apply(&self, radiance: Vec3) -> Vec3 {
        radiance * self.factor(radiance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_within_the_limits_is_unchanged() {
        let clamp = SampleClamp { max_component: 10.0, max_luminance: 5.0 };
        for l in [Vec3::ZERO, Vec3::new(9.9, 1.0, 0.5), Vec3::splat(4.99)] {
            assert_eq!(clamp.factor(l), 1.0, "{l}");
        }
        assert!(SampleClamp::default().is_off());
        assert_eq!(SampleClamp::default().factor(Vec3::splat(1e30)), 1.0);
    }

    #[test]
    fn the_largest_component_is_brought_to_the_limit_keeping_the_colour() {
        let clamp = SampleClamp { max_component: 10.0, ..Default::default() };
        let l = Vec3::new(40.0, 20.0, 4.0);
        let got = clamp.apply(l);
        assert_eq!(got, Vec3::new(10.0, 5.0, 1.0));
    }

    #[test]
    fn the_luminance_is_brought_to_the_limit() {
        let clamp = SampleClamp { max_luminance: 2.0, ..Default::default() };
        let got = clamp.apply(Vec3::new(3.0, 8.0, 1.0));
        assert!((luminance(got) - 2.0).abs() < 1e-6, "{got}");
        assert!((got.y / got.x - 8.0 / 3.0).abs() < 1e-6, "the colour is kept: {got}");
    }

    #[test]
    fn both_limits_hold_together() {
        let clamp = SampleClamp { max_component: 6.0, max_luminance: 1.0 };
        let got = clamp.apply(Vec3::new(12.0, 2.0, 0.0));
        assert!(got.max_element() <= 6.0 && luminance(got) <= 1.0 + 1e-6, "{got}");
        assert!((luminance(got) - 1.0).abs() < 1e-6, "{got}");
    }

    #[test]
    fn a_sample_that_is_not_finite_is_left_alone() {
        let clamp = SampleClamp { max_component: 1.0, max_luminance: 1.0 };
        let got = clamp.apply(Vec3::new(f32::NAN, 0.0, 0.0));
        assert!(got.x.is_nan());
        assert_eq!(clamp.factor(Vec3::new(f32::INFINITY, 1.0, 0.0)), 1.0);
    }
}
