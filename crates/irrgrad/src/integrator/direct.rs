//! Direct light only: the path tracer with no bounces (next-event estimation and one
//! environment ray at the first hit).
use super::path::PathIntegrator;
use super::pixel_state::PixelState;
use super::{CameraSample, IntegratorError, PixelIntegrator};
use crate::scene::IntegratorDesc;
use crate::world::Tracer;
use glam::Vec3;
use irrgrad_math::sampler::Stream;
use irrgrad_math::settings::Parameters;

/// The direct-lighting integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DirectIntegrator;

impl DirectIntegrator {
    /// It has no parameters.
    pub fn create(_: &Parameters, _: &IntegratorDesc, _: &mut Vec<String>) -> Result<Self, IntegratorError> {
        Ok(DirectIntegrator)
    }
}

impl PixelIntegrator for DirectIntegrator {
    fn name(&self) -> &'static str {
        "direct"
    }
    fn bounces(&self) -> u32 {
        0
    }
    fn aov_layers(&self) -> &'static [&'static str] {
        &["direct", "indirect"]
    }
    fn li(
        &self,
        tracer: &mut Tracer,
        pixel: &mut PixelState,
        sample: &CameraSample,
        stream: &mut Stream,
        values: &mut [Vec3],
    ) {
        PathIntegrator { max_bounces: 0 }.li(tracer, pixel, sample, stream, values)
    }
}
