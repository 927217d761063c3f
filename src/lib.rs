//! irrgrad: an offline renderer on Embree for large mesh scenes and irradiance-caching studies.
//!
//! Data flows one way: scene file → [`scene::SceneDescription`] → [`world::World`] (Embree scene
//! + materials + lights) → integrator (+ irradiance cache) → [`film::Film`] → EXR/PNG.
pub mod embree;
pub mod scene;
pub mod transform;
