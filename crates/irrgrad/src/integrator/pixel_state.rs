//! What next-event estimation knows of the pixel a camera sample belongs to, passed to it as an
//! argument ([`PixelState`]): the light importances kept for the pixel's hits
//! ([`crate::light::pixel`]) and whether the pixel is supersampled. The adaptive sampling
//! component ([`super::adaptive`]) opens and closes it for each pixel; a vertex outside any
//! pixel (a gather's, a test's) takes [`PixelState::outside_pixel`].
use crate::light::pixel::PixelLights;

/// The per-pixel state of next-event estimation (module doc); one per thread, reused from pixel
/// to pixel (its buffers stay allocated).
#[derive(Clone, Debug, Default)]
pub struct PixelState {
    /// The light importances kept for the camera samples of the pixel being estimated;
    /// inactive (every hit takes its own pass) outside a pixel.
    pub lights: PixelLights,
    /// Whether the pixel takes more camera samples than the render's spp (an edge pixel): its
    /// many positions already average many light choices, so a camera hit chooses one light
    /// where it would otherwise choose two.
    pub supersampled: bool,
}

impl PixelState {
    /// A state that keeps nothing and says the pixel is not supersampled: for vertices that
    /// belong to no pixel's run of camera samples (gathers, fallbacks, tests and studies).
    pub fn outside_pixel() -> PixelState {
        PixelState::default()
    }

    /// The camera samples of a new pixel follow on this thread, in order (`supersampled`: the
    /// pixel takes more than the render's spp).
    pub fn begin_pixel(&mut self, supersampled: bool) {
        self.lights.begin_pixel();
        self.supersampled = supersampled;
    }

    /// The pixel's samples are done: later hits keep nothing.
    pub fn end_pixel(&mut self) {
        self.supersampled = false;
        self.lights.end_pixel();
    }
}
