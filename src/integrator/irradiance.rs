//! The `irradiancecache` integrator (stub; being written).
use crate::render::{RenderError, RenderOptions, RenderOutput};
use crate::world::World;

pub fn render(_world: &World, _opts: &RenderOptions) -> Result<RenderOutput, RenderError> {
    Err(RenderError::Setting("irradiancecache is not written yet".into()))
}
